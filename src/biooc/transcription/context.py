"""The node context a criterion is built in: what it may read of the NLP under construction.

A criterion (:mod:`biooc.transcription.criteria`) is a function ``(ctx, **options)`` of a
:class:`NodeContext` that returns its terms as node functions applied to index arrays of the
decision variables. The context gives:

====================  ==================================================================
``ctx.problem``       the :class:`~biooc.transcription.problem.OptimalControlProblem`
``ctx.chain``         its chain; ``ctx.n_steps`` N
``ctx.fn``            the model's :class:`~biooc.transcription.nodes.NodeFunctions`
``ctx.layout``        the :class:`~biooc.transcription.layout.DecisionLayout`
``ctx.idx(b, ns)``    (size, len(ns)) indices into x of block ``b`` at the nodes ``ns``
``ctx.dt(n)``         the time step input for n instances (x part or NLP parameter)
``ctx.cached(k, f)``  the node function ``f()`` built once per model under key ``k``
``ctx.starts_at_rest``  the motion starts from rest (zero initial momentum)
====================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from biooc.transcription.layout import DecisionBlock, DecisionLayout
from biooc.transcription.nodes import NodeFunctions
from biooc.transcription.problem import OptimalControlProblem


class NodeContext:
    """The decision variables, time step and node functions a criterion is built from.

    Parameters
    ----------
    problem : the problem being transcribed. layout : its decision layout.
    nodes : the node functions of its model. p : the NLP parameters.
    dt_slice : the entry of p of a fixed time step (None with a free time step, which is a
        decision variable).
    """

    def __init__(
        self,
        problem: OptimalControlProblem,
        layout: DecisionLayout,
        nodes: NodeFunctions,
        p: ca.MX,
        dt_slice: slice | None,
    ) -> None:
        self.problem = problem
        self.chain = problem.chain
        self.fn = nodes
        self.n_steps = problem.n_steps
        self.layout = layout
        self._p = p
        self._dt_slice = dt_slice

    def idx(self, block: DecisionBlock, nodes) -> np.ndarray:
        """(size, len(nodes)) indices into x of ``block`` at ``nodes``; (0, n) for a block the
        problem does not have (controls ``c`` or activations ``a`` of a model without them)."""
        nodes = list(nodes)
        lay = self.layout
        if not nodes or not lay.has(block, nodes[0]):
            return np.zeros((0, len(nodes)), int)
        slices = [lay.slice(block, n) for n in nodes]
        return np.array([np.arange(s.start, s.stop) for s in slices]).T

    def dt(self, n: int):
        """The time step input for n instances: x-part (free time) or the parameter."""
        if self.problem.free_time:
            return np.full((1, n), self.layout.slice(DecisionBlock.DT).start)
        return self._p[self._dt_slice]

    def cached(self, key: str, build: Callable[[], ca.Function]) -> ca.Function:
        """A node function built once per model (kept on the node functions)."""
        store = self.fn.extra
        if key not in store:
            store[key] = build()
        return store[key]

    @property
    def starts_at_rest(self) -> bool:
        return self.problem.starts_at_rest
