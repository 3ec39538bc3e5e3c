"""Named slices of the decision vector: one table, one place.

Decision vector of the DMOCC transcription, node-major so that the constraint Jacobian is
banded (each block couples only neighbouring nodes):

=========  ===============  =====================  =====================================
block      nodes            size                   meaning (unit)
=========  ===============  =====================  =====================================
``q``      0..N             12K                    redundant configuration q_n (m, 1)
``u``      1..N             n_dof                  increment, q_n = F(u_n, q_n-1) (m, rad)
``c``      0..N-1           n_controls             controls on [t_n, t_n+1] (N m)
``a``      0..N-1           n_muscles              muscle activations on [t_n, t_n+1] (1)
``e``      0..N-1 (opt.)    n_muscles              excitations on [t_n, t_n+1] (1), with
                                                   activation dynamics
``a_node`` 0..N (opt.)      n_muscles              activation states a_n at the nodes (1);
                                                   then ``a`` is their midpoint
``lam``    1..N-1 (opt.)    m                      multipliers of the full DEL (N, N m)
``dt``     (opt.)           1                      free time step (s)
=========  ===============  =====================  =====================================

Within node n the order is q_n, u_n, c_n, a_n, e_n, a_node_n, lam_n; ``dt`` comes last.
The blocks are named by :class:`DecisionBlock`; :meth:`DecisionLayout.pack` is the one way to
build a numeric decision vector from them.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import casadi as ca
import numpy as np


class DecisionBlock(str, Enum):
    """The blocks of the decision vector (the table of the module docstring)."""

    Q = "q"
    U = "u"
    C = "c"
    A = "a"
    E = "e"
    A_NODE = "a_node"
    LAM = "lam"
    DT = "dt"


@dataclass(frozen=True)
class Entry:
    """One block of the layout at one node: its first index and size."""

    name: DecisionBlock
    node: int
    start: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class DecisionLayout:
    """The layout of the decision vector for N steps."""

    def __init__(
        self,
        n_steps: int,
        n_q: int,
        n_dof: int,
        n_controls: int,
        n_multipliers: int = 0,
        free_time: bool = False,
        n_muscles: int = 0,
        activation_states: bool = False,
    ) -> None:
        B = DecisionBlock
        self.n_steps = n_steps
        self.blocks: dict[tuple[DecisionBlock, int], Entry] = {}
        start = 0
        for n in range(n_steps + 1):
            entries = [(B.Q, n_q)]
            if n >= 1:
                entries.append((B.U, n_dof))
            if n <= n_steps - 1 and n_controls:
                entries.append((B.C, n_controls))
            if n <= n_steps - 1 and n_muscles:
                entries.append((B.A, n_muscles))
            if activation_states and n_muscles:
                if n <= n_steps - 1:
                    entries.append((B.E, n_muscles))
                entries.append((B.A_NODE, n_muscles))
            if n_multipliers and 1 <= n <= n_steps - 1:
                entries.append((B.LAM, n_multipliers))
            for name, size in entries:
                self.blocks[(name, n)] = Entry(name, n, start, size)
                start += size
        if free_time:
            self.blocks[(B.DT, 0)] = Entry(B.DT, 0, start, 1)
            start += 1
        self.size = start
        self.free_time = free_time
        self.has_multipliers = bool(n_multipliers)

    def slice(self, name: DecisionBlock, node: int = 0) -> slice:
        """Slice of block ``name`` at ``node``."""
        return self.blocks[(DecisionBlock(name), node)].slice

    def has(self, name: DecisionBlock, node: int = 0) -> bool:
        return (DecisionBlock(name), node) in self.blocks

    def nodes(self, name: DecisionBlock) -> list[int]:
        name = DecisionBlock(name)
        return sorted(n for (b, n) in self.blocks if b is name)

    def get(self, x, name: DecisionBlock, node: int = 0):
        """Block ``name`` at ``node`` of a symbolic or numeric decision vector."""
        return x[self.slice(name, node)]

    def stack(self, x: np.ndarray, name: DecisionBlock) -> np.ndarray:
        """All nodes of block ``name`` of a numeric vector, (n_nodes, size)."""
        return np.array([np.asarray(x[self.slice(name, n)]).ravel() for n in self.nodes(name)])

    def symbol(self) -> ca.SX:
        return ca.SX.sym("x", self.size)

    def pack(
        self,
        values: dict[DecisionBlock, np.ndarray],
        fill: float = 0.0,
        base: np.ndarray | None = None,
    ) -> np.ndarray:
        """A numeric vector from per-block arrays (n_nodes, size), a free time step ``dt``
        as a number; the blocks not given are ``fill``, or those of ``base``."""
        x = np.full(self.size, fill) if base is None else np.array(base, float)
        for name, arr in values.items():
            arr = np.atleast_2d(np.asarray(arr, float))
            for k, n in enumerate(self.nodes(name)):
                x[self.slice(name, n)] = arr[k]
        return x
