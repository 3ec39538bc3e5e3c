"""The decision layout: every entry of x belongs to one block, and pack is the inverse of
stack (the one way to build a numeric decision vector)."""

from __future__ import annotations

import numpy as np

from biooc.transcription.layout import DecisionBlock, DecisionLayout

B = DecisionBlock


def _layout(**kw) -> DecisionLayout:
    return DecisionLayout(5, 24, 4, 3, n_multipliers=7, free_time=True, n_muscles=2, **kw)


def test_blocks_tile_the_decision_vector():
    lay = _layout(activation_states=True)
    covered = np.zeros(lay.size, int)
    for entry in lay.blocks.values():
        covered[entry.slice] += 1
    assert np.all(covered == 1)
    assert lay.nodes(B.Q) == list(range(6)) and lay.nodes(B.U) == list(range(1, 6))
    assert lay.nodes(B.LAM) == list(range(1, 5)) and lay.nodes(B.A_NODE) == list(range(6))
    assert lay.slice(B.DT).stop == lay.size


def test_pack_is_the_inverse_of_stack():
    lay = _layout()
    rng = np.random.default_rng(0)
    values = {
        b: rng.normal(size=(len(lay.nodes(b)), lay.blocks[(b, lay.nodes(b)[0])].size))
        for b in (B.Q, B.U, B.C, B.A, B.LAM)
    }
    x = lay.pack({**values, B.DT: 0.02})
    for b, v in values.items():
        assert np.array_equal(lay.stack(x, b), v)
    assert x[lay.slice(B.DT)][0] == 0.02
    # a base vector keeps the blocks not given
    act = np.full_like(values[B.A], 0.5)
    y = lay.pack({B.A: act}, base=x)
    assert np.array_equal(lay.stack(y, B.A), act)
    assert np.array_equal(lay.stack(y, B.Q), values[B.Q]) and y[lay.slice(B.DT)][0] == 0.02
    assert np.array_equal(lay.stack(x, B.A), values[B.A])  # the base is not modified
