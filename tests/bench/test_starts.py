"""The arithmetic of the starts table (:mod:`biooc.bench.starts`) on synthetic objectives:
nothing is solved."""

from __future__ import annotations

import math

import pytest

from biooc.bench.starts import STARTS_SCENARIOS, label, starts_row


def _starts(objectives, failed=()):
    return [
        {"seed": s, "status": "Infeasible_Problem_Detected" if s in failed else "Solve_Succeeded",
         "success": s not in failed, "iterations": 10, "objective": v, "wall_time_s": 1.0}
        for s, v in enumerate(objectives)
    ]  # fmt: skip


def test_best_median_worst_and_the_fraction_near_the_best_count_successes_only():
    # seed 3 failed at a lower objective: it neither is the best nor counts as near it
    row = starts_row("x", _starts([2.0, 1.005, 1.0, 0.5, 3.0, 1.02], failed={3}))
    assert (row["n_starts"], row["n_succeeded"]) == (6, 5)
    assert (row["best"], row["median"], row["worst"]) == (1.0, 1.02, 3.0)
    assert row["best_seed"] == 2
    assert row["fraction_within_1_percent"] == pytest.approx(2 / 6)  # 1.0 and 1.005
    assert row["best_of_first_k_rel"] == pytest.approx([1.0, 0.005, 0, 0, 0, 0])
    assert row["k_reproducible"] == 2  # 1.005 is within 0.5 % of 1.0


def test_negative_objectives_use_the_magnitude_of_the_best():
    # minus a speed: -12.76 m/s is the best; -12.70 is 0.47 % above it, -11.76 7.8 %
    row = starts_row("throw", _starts([-11.76, -12.0, -12.70, -12.76, -11.0]))
    assert row["best"] == -12.76 and row["worst"] == -11.0 and row["median"] == -12.0
    assert row["best_seed"] == 3
    assert row["fraction_within_1_percent"] == pytest.approx(2 / 5)
    gaps = row["best_of_first_k_rel"]
    assert gaps[0] == pytest.approx(1.0 / 12.76)
    assert gaps[2] == pytest.approx(0.06 / 12.76)
    assert all(g >= 0 for g in gaps) and gaps[-1] == 0
    assert row["k_reproducible"] == 3


def test_starts_before_the_first_success_have_no_gap():
    row = starts_row("x", _starts([float("nan"), 5.0, 4.0], failed={0}))
    assert row["best_of_first_k_rel"][0] is None
    assert row["best_of_first_k_rel"][1:] == pytest.approx([0.25, 0.0])
    assert row["k_reproducible"] == 3


def test_no_success_gives_an_empty_row():
    row = starts_row("x", _starts([1.0, 2.0], failed={0, 1}))
    assert row["n_succeeded"] == 0 and math.isnan(row["best"])
    assert row["fraction_within_1_percent"] == 0 and row["k_reproducible"] is None
    assert row["best_of_first_k_rel"] == [None, None]


def test_the_table_covers_every_shipped_muscle_scenario():
    from biooc.bench import MUSCLE_SCENARIOS

    labels = {label(n, v) for n, v in STARTS_SCENARIOS}
    assert set(MUSCLE_SCENARIOS) <= labels
    assert "weight_lift-mass_10" in labels


def test_every_shipped_muscle_scenario_sets_the_measured_k():
    """Issue 14: each shipped muscle scenario (and variant) sets solver.starts to at least the
    K of the 16-start table (tests/data/starts_table.json), so that `biooc solve` reaches the
    16-start best within 0.5 % on the machine that measured it."""
    import json
    from pathlib import Path

    from biooc.scenario.load import load_scenario

    root = Path(__file__).resolve().parents[2]
    table = json.loads((root / "tests/data/starts_table.json").read_text())
    rows = {r["scenario"]: r for r in table["rows"]}
    for name, variant in STARTS_SCENARIOS:
        row = rows[label(name, variant)]
        assert row["n_starts"] >= 2, row["scenario"]
        loaded = load_scenario(root / "scenarios" / f"{name}.yaml", variant=variant)
        assert loaded.spec.solver.starts >= row["k_reproducible"], (
            row["scenario"], loaded.spec.solver.starts, row["k_reproducible"])  # fmt: skip
