"""A separable NLP assembled from node functions, with exact derivatives built per node.

Every constraint block and every criterion term of the DMOCC transcription is one SX
function of the decision variables of a few neighbouring nodes, applied to many instances
(nodes or intervals). This module keeps them in that form:

- the constraint values are ``g = A_g vec(phi_b(z_bk))`` over blocks b and instances k;
- the Jacobian nonzeros are ``A_J vec(d phi_b / dz (z_bk))``;
- the Hessian of the Lagrangian (upper triangle) is ``A_H vec(triu(d^2 (mu_bk . phi_b) /
  dz^2))`` with ``mu_bk`` the multipliers of the rows of instance k (the objective weight for
  terms): each local Hessian's upper triangle, every entry put in the global upper triangle,

where the ``A`` are constant 0/1 matrices computed once from the index arrays (they
place, and where an entry of x occurs in several instances, sum, the local values), applied
as gathers (:class:`Placement`: one gather per rank of shared entries, never a sparse
product: for reach at N = 208 the product with the 227,331 Jacobian entries alone took
68 ms to construct). The
derivative functions of each node function are built once and applied to all instances with
``Function.map``, so construction time and memory do not grow with the number of nodes, and
the result is the exact Hessian with the banded structure of the transcription.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biooc.transcription.cache import derivatives
from biooc.transcription.cache_store import NodeDerivatives


@dataclass
class Block:
    """One node function over its instances.

    Attributes
    ----------
    name : constraint block name, or the criterion name for an objective term.
    fn : SX Function; inputs are the x-parts (in the order of ``x_index``), then the shared
        inputs; one output (rows per instance, a scalar for a term).
    x_index : per x-part, an integer array (size, n_instances) of indices into x.
    shared : the shared inputs, each a casadi expression of p or a constant (DM).
    rows : (rows, n_instances) indices into g (repeated rows are summed); None for a term.
    dynamic : the rows are equations of motion (divided by the momentum scale for Ipopt).
    split : (outer, inner) where fn is outer(x-parts, shared, inner(x-parts, shared)) with a
        small inner part (the joint angles of the muscle paths), whose derivatives are then
        assembled by the chain rule (:func:`biooc.transcription.cache_store.build_derivatives`);
        their inputs ordered as fn's, outer's angles last.
    """

    name: str
    fn: ca.Function
    x_index: list[np.ndarray]
    shared: list
    n_instances: int
    rows: np.ndarray | None = None
    dynamic: bool = False
    split: tuple[ca.Function, ca.Function] | None = None

    @property
    def z_index(self) -> np.ndarray:
        """(n_z, n_instances): x index of every local input entry."""
        if not self.x_index:
            return np.zeros((0, self.n_instances), int)
        return np.vstack(self.x_index)


def make_block(name: str, fn: ca.Function, inputs: list, n: int, split=None, **kw) -> Block:
    """A block of ``fn`` with ``inputs`` in fn's input order: an integer array (size, n) is an
    x-part, anything else a shared input (a p-expression or a constant). The function (and
    the outer and inner functions of its ``split``) is wrapped once (cached on fn) so that its
    x-parts come first."""
    is_x = tuple(isinstance(a, np.ndarray) for a in inputs)
    cache = _WRAPPERS.setdefault(id(fn), (fn, {}))[1]
    if is_x not in cache:
        order = [i for i, x in enumerate(is_x) if x] + [i for i, x in enumerate(is_x) if not x]
        tag = "".join("x" if x else "s" for x in is_x)
        wrapped = _reordered(fn, order, tag)
        if split is not None:
            outer, inner = split
            split = (_reordered(outer, [*order, len(order)], tag), _reordered(inner, order, tag))
        cache[is_x] = (wrapped, split)
    wrapped, split = cache[is_x]
    xs = [
        np.asarray(a, int).reshape(-1, n) if np.asarray(a).size else np.zeros((0, n), int)
        for a, x in zip(inputs, is_x, strict=True)
        if x
    ]
    shared = [a for a, x in zip(inputs, is_x, strict=True) if not x]
    return Block(name, wrapped, xs, shared, n, split=split, **kw)


def _reordered(fn: ca.Function, order: list[int], tag: str) -> ca.Function:
    """fn with its inputs in ``order`` (an SX function where fn is one). An SX function's
    expressions are its own and not searched for common subexpressions here: that happens
    where its derivatives are built (:func:`biooc.transcription.cache_store.build_derivatives`),
    on a cache miss only."""
    if fn.is_a("SXFunction"):
        ins = fn.sx_in()
        return ca.Function(f"{fn.name()}_{tag}", [ins[i] for i in order], fn.call(ins))
    ins = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    return ca.Function(f"{fn.name()}_{tag}", [ins[i] for i in order], fn.call(ins), _CSE)


_WRAPPERS: dict[int, tuple] = {}


_CSE = {"cse": True}


def _mapped(fn: ca.Function, n: int, args: list):
    """fn on n instances: x-parts (size, n) column per instance, shared inputs broadcast."""
    out = fn(*args) if n == 1 else fn.map(n, "serial")(*args)
    return out[0] if isinstance(out, (list, tuple)) else out


def _sparsity(n_rows: int, n_cols: int, indptr: np.ndarray, rows: np.ndarray) -> ca.Sparsity:
    """A column-compressed sparsity from numpy arrays; ``Sparsity.compressed`` of one list
    converts three times faster than the four-argument constructor."""
    return ca.Sparsity.compressed(np.r_[n_rows, n_cols, indptr, rows].astype(np.int64).tolist())


@dataclass(frozen=True)
class Placement:
    """Where local values go in a global vector: ``out[j] = sum of v[i] over slot[i] = j``,
    evaluated as one gather of each slot's first contribution and, for every further rank of
    contributions (entries that several instances share), one gather and one addition on
    those slots only. ``first`` (n_out,) and ``ranks`` [(slots, sources)] index into v."""

    n_out: int
    first: np.ndarray
    ranks: tuple[tuple[np.ndarray, np.ndarray], ...]

    def __call__(self, v: ca.MX) -> ca.MX:
        """The global vector (n_out, 1) of the local values v; the sums run in increasing
        order of the local index, as the product with a 0/1 matrix would."""
        if self.n_out == 0:
            return ca.MX(0, 1)
        out = v.nz[self.first.tolist()]
        for slots, sources in self.ranks:
            s = slots.tolist()
            out.nz[s] = out.nz[s] + v.nz[sources.tolist()]
        return out


def _placement(key: np.ndarray, keep: np.ndarray | None = None, source: np.ndarray | None = None):
    """The distinct values of ``key`` (sorted) and the :class:`Placement` on them of the
    local values ``v[source]`` (default ``source`` = arange: entry i is v[i]; an index listed
    twice is summed twice), entries where ``keep`` is False dropped, from one stable sort."""
    src = np.arange(key.size) if keep is None else np.flatnonzero(keep)
    order = np.argsort(key[src], kind="stable")  # sources in increasing order within a key
    src = src[order]
    sk = key[src]
    new = np.r_[True, sk[1:] != sk[:-1]] if sk.size else np.zeros(0, bool)
    start = np.flatnonzero(new)
    slot = np.cumsum(new) - 1
    rank = np.arange(sk.size) - start[slot]
    if source is not None:
        src = np.asarray(source, np.int64)[src]
    ranks = tuple((slot[rank == r], src[rank == r]) for r in range(1, int(rank.max(initial=0)) + 1))
    return sk[start], Placement(start.size, src[start], ranks)


def _assembly(
    n_rows: int,
    n_cols: int,
    rows: np.ndarray,
    cols: np.ndarray,
    upper: bool = False,
    source: np.ndarray | None = None,
):
    """Sparsity of the global matrix with entries at (rows, cols) (duplicates summed), the row
    of each of its nonzeros and the :class:`Placement` of the local values (entry i is
    ``v[source[i]]``, default ``v[i]``) in its nonzeros; entries below the diagonal are
    dropped when ``upper``."""
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    key = cols * n_rows + rows  # column-major position of each local entry
    unique, place = _placement(key, rows <= cols if upper else None, source)
    u_c, u_r = np.divmod(unique, n_rows)
    indptr = np.searchsorted(u_c, np.arange(n_cols + 1))
    return _sparsity(n_rows, n_cols, indptr, u_r), u_r, place


def _upper_entries(hr, hc, Z: np.ndarray):
    """Global (rows, cols) of a local upper-triangle Hessian's entries (hr <= hc, local
    indices into the instance's inputs Z (n_z, n)), each put in the global upper triangle,
    and the entries to count twice: an off-diagonal local entry whose two inputs are one
    entry of x stands for itself and its mirror, both on x's diagonal."""
    hr, hc = np.asarray(hr, np.int64), np.asarray(hc, np.int64)
    R, C = Z[hr].ravel(order="F"), Z[hc].ravel(order="F")
    off = np.tile(hr != hc, Z.shape[1])
    return np.minimum(R, C), np.maximum(R, C), off & (R == C)


def _mask_factor(mask: np.ndarray, factor) -> ca.MX:
    """Per entry: ``factor`` where ``mask`` is set, 1 elsewhere (``mask * factor + (1 -
    mask)`` with both 0/1 vectors sparse, so that each entry is exactly one of the two)."""

    def ones(where: np.ndarray) -> ca.DM:
        idx = np.flatnonzero(where)
        return ca.DM(_sparsity(where.size, 1, np.array([0, idx.size]), idx), 1.0)

    return ca.densify(ones(mask) * factor + ones(~mask))


class SeparableNLP:
    """The NLP functions of constraint blocks and objective terms (see the module docstring).

    ``weights`` gives, for each term block name, the p-expression of its weight;
    ``objective_scale`` multiplies the objective; ``dynamic_factor`` multiplies the dynamic
    rows in Ipopt's scaled view. All functions take (x, p). The values are assembled at
    construction, from the node functions of the derivative entries (compiled where the
    cache has them); the NLP's derivative functions when :meth:`functions` is first called.
    """

    def __init__(
        self,
        x: ca.MX,
        p: ca.MX,
        constraints: list[Block],
        terms: list[Block],
        n_g: int,
        weights: dict[str, ca.MX],
        objective_scale: ca.MX,
        dynamic_factor: ca.MX,
    ) -> None:
        self.x, self.p, self.n_g = x, p, n_g
        self.constraints, self.term_blocks = constraints, terms
        # each block's inputs, gathered once: the values and the derivatives apply to them
        self._block_args = {id(b): self._gather(b) for b in [*constraints, *terms]}
        self.weights, self.objective_scale = weights, objective_scale
        self.derivative_sources: dict[str, NodeDerivatives] = {}
        g_rows = []
        dyn_rows = np.zeros(n_g, bool)
        for blk in constraints:
            g_rows.append(blk.rows.ravel(order="F"))
            if blk.dynamic:
                dyn_rows[blk.rows.ravel()] = True
        g_slots, self._place_g = _placement(np.concatenate(g_rows))
        if g_slots.size != n_g or (g_slots != np.arange(n_g)).any():
            raise ValueError("the constraint blocks do not cover every row of g")
        self.dynamic_rows = dyn_rows
        self.factor = _mask_factor(dyn_rows, dynamic_factor)
        self._dynamic_factor = dynamic_factor
        # of the node functions themselves: SX, so that CasADi can differentiate them
        self.g, self.terms, self.f = self._values(lambda blk: blk.fn)
        self.g_scaled = self.g * self.factor
        self.objective = objective_scale * self.f
        self._functions: dict | None = None
        self.ipopt_values: tuple[ca.MX, ca.MX] | None = None  # set by functions()

    def _values(self, function_of) -> tuple[ca.MX, dict[str, ca.MX], ca.MX]:
        """g, the terms by name and the weighted objective f (before its scale), with each
        block's node function ``function_of(blk)``."""
        values = [
            ca.vec(_mapped(function_of(blk), blk.n_instances, self._args(blk)))
            for blk in self.constraints
        ]
        g = self._place_g(ca.vertcat(*values))
        terms: dict[str, ca.MX] = {}
        for blk in self.term_blocks:
            total = ca.sum2(_mapped(function_of(blk), blk.n_instances, self._args(blk)))
            terms[blk.name] = terms.get(blk.name, 0) + total
        f = 0
        for name, value in terms.items():
            f += self.weights[name] * value
        return g, terms, f if terms else ca.MX(0)

    def _derivatives(self, blk: Block) -> NodeDerivatives:
        """The block's node function with its derivatives, from the cache or built (once per
        node function); its ``value`` is the function the NLP evaluates (compiled where the
        cache has it)."""
        key = blk.fn.name()
        if key not in self.derivative_sources:
            self.derivative_sources[key] = derivatives(blk.fn, len(blk.x_index), blk.split)
        return self.derivative_sources[key]

    def _args(self, blk: Block) -> list:
        """The inputs of one of this NLP's blocks (see :meth:`_gather`)."""
        return self._block_args[id(blk)]

    def _gather(self, blk: Block) -> list:
        """The block's inputs: its x-parts gathered from x, then the shared inputs."""
        x = self.x
        xs = [
            ca.reshape(x[ix.ravel(order="F").tolist()], ix.shape[0], ix.shape[1])
            if ix.shape[0]
            else ca.MX(0, ix.shape[1])
            for ix in blk.x_index
        ]
        return xs + list(blk.shared)

    def functions(self) -> dict[str, ca.Function]:
        """The functions Ipopt needs (CasADi's ``nlpsol`` option names): ``grad_f``,
        ``jac_g`` and ``hess_lag``, for the scaled NLP (objective times its scale, the
        dynamic rows of g times the dynamic factor). Built once; with them
        :attr:`ipopt_values`, the scaled objective and g of the same node functions (for
        ``nlpsol``'s f and g: equal to :attr:`objective` and :attr:`g_scaled`, evaluated
        compiled where the cache has the node functions)."""
        if self._functions is None:
            self._functions = self._build_derivatives()
        return self._functions

    def _build_derivatives(self) -> dict[str, ca.Function]:
        x, p, n_g = self.x, self.p, self.n_g
        n_x = x.shape[0]
        lam_g = ca.MX.sym("lam_g", n_g)
        lam_f = ca.MX.sym("lam_f")
        jac_vals, j_rows, j_cols = [], [], []
        h_vals, h_rows, h_cols, h_twice = [], [], [], []
        for blk in self.constraints:
            d, a, n, Z = self._derivatives(blk), self._args(blk), blk.n_instances, blk.z_index
            jr, jc = d.jac_sparsity.get_triplet()
            if len(jr):
                jac_vals.append(ca.vec(_mapped(d.jac, n, a)))
                j_rows.append(blk.rows[np.asarray(jr)].ravel(order="F"))
                j_cols.append(Z[np.asarray(jc)].ravel(order="F"))
            hr, hc = d.hess_sparsity.get_triplet()
            if len(hr):
                mu = ca.reshape(lam_g[blk.rows.ravel(order="F").tolist()], *blk.rows.shape)
                h_vals.append(ca.vec(_mapped(d.hess, n, [*a, mu])))
                r, c, twice = _upper_entries(hr, hc, Z)
                h_rows.append(r)
                h_cols.append(c)
                h_twice.append(twice)
        grad_vals, grad_cols = [], []
        for blk in self.term_blocks:
            d, a, n, Z = self._derivatives(blk), self._args(blk), blk.n_instances, blk.z_index
            w = self.weights[blk.name] * self.objective_scale
            gr, _ = d.grad_sparsity.get_triplet()
            if len(gr):
                grad_vals.append(w * ca.vec(_mapped(d.grad, n, a)))
                grad_cols.append(Z[np.asarray(gr)].ravel(order="F"))
            hr, hc = d.hess_sparsity.get_triplet()
            if len(hr):
                mu = ca.repmat(lam_f * w, 1, n)
                h_vals.append(ca.vec(_mapped(d.hess, n, [*a, mu])))
                r, c, twice = _upper_entries(hr, hc, Z)
                h_rows.append(r)
                h_cols.append(c)
                h_twice.append(twice)

        def cat(parts):
            return np.concatenate(parts) if parts else np.zeros(0, int)

        jac_sp, row_of_nz, place_J = _assembly(n_g, n_x, cat(j_rows), cat(j_cols))
        jac_nz = place_J(ca.vertcat(*jac_vals)) if jac_vals else ca.MX(0, 1)
        dyn_nz = self.dynamic_rows[row_of_nz] if row_of_nz.size else np.zeros(0, bool)
        nz_factor = _mask_factor(dyn_nz, self._dynamic_factor)
        jac = ca.MX(jac_sp, jac_nz * nz_factor)
        gc = cat(grad_cols)
        grad_sp, _, place_grad = _assembly(n_x, 1, gc, np.zeros(gc.size, int))
        grad_nz = place_grad(ca.vertcat(*grad_vals)) if grad_vals else ca.MX(0, 1)
        grad = ca.densify(ca.MX(grad_sp, grad_nz))
        # the local Hessians' upper triangles, in the global one; an entry that stands for
        # itself and its mirror on x's diagonal is placed twice
        h_r, h_c = cat(h_rows), cat(h_cols)
        twice = np.flatnonzero(cat(h_twice)) if h_twice else np.zeros(0, int)
        source = np.r_[np.arange(h_r.size), twice]
        hess_sp, _, place_H = _assembly(
            n_x, n_x, np.r_[h_r, h_r[twice]], np.r_[h_c, h_c[twice]], source=source
        )
        h_nz = place_H(ca.vertcat(*h_vals)) if h_vals else ca.MX(0, 1)
        hess = ca.Function("hess_unscaled", [x, p, lam_f, lam_g], [ca.MX(hess_sp, h_nz)])
        lam_s = ca.MX.sym("lam_g", n_g)
        # the values Ipopt sees, of the derivative entries' node functions (compiled where the
        # cache has them: not differentiable by CasADi, which these need not be)
        g, _, f = self._values(lambda blk: self._derivatives(blk).value)
        self.ipopt_values = (self.objective_scale * f, g * self.factor)
        return {
            "grad_f": ca.Function(
                "nlp_grad_f", [x, p], [self.ipopt_values[0], grad], ["x", "p"], ["f", "grad_f_x"]
            ),
            "jac_g": ca.Function(
                "nlp_jac_g", [x, p], [self.ipopt_values[1], jac], ["x", "p"], ["g", "jac_g_x"]
            ),
            # the multipliers of the scaled rows act on the unscaled rows times the factor
            "hess_lag": ca.Function(
                "nlp_hess_l",
                [x, p, lam_f, lam_s],
                [hess(x, p, lam_f, lam_s * self.factor)],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            ),
        }
