"""``biooc solve`` and ``biooc compare`` as a user meets them: a real process, its exit code,
its one-line errors and the result files it writes (coarse grids)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from biooc.transcription.criteria import CRITERIA
from tests.cli.test_cli import SCENARIOS, assert_one_line_error, biooc_cli

REACH = SCENARIOS / "reach.yaml"
FINGER = SCENARIOS / "finger_grasp.yaml"
NODES = 8

SOLVER_ATTRIBUTES = (
    "status",
    "success",
    "iterations",
    "wall_time_s",
    "objective",
    "criterion",
    "constraint_violation",
    "term_effort",
    "biooc_version",
    "casadi_version",
    "ipopt_version",
    "linear_solver",
    "options",
    "scenario_sha256",
)


@pytest.fixture(scope="module")
def reach_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("solve") / "reach.h5"
    proc = biooc_cli("solve", REACH, "--nodes", NODES, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "Solve_Succeeded" in proc.stderr
    return out


def test_solve_writes_an_optimal_control_result(reach_file):
    with h5py.File(reach_file, "r") as f:
        assert f.attrs["kind"] == "optimal_control"
        tau = f["controls/tau"]
        assert tau.shape == (NODES, 7)  # shoulder 3, elbow 2, wrist 2
        assert tau.attrs["unit"] == "N m"
        assert f["time"].shape == (NODES + 1,)
        dt = float(f["time_step"][()])
        assert dt == pytest.approx(0.52 / NODES, rel=1e-12)  # the fixed duration is kept
        assert f["time_step"].attrs["unit"] == "s"
        assert np.allclose(np.diff(f["time"]), dt, rtol=1e-12)
        bounds = {"shoulder": 50.0, "elbow": 20.0, "wrist": 5.0}
        slices = json.loads(f["controls"].attrs["joints"])
        for joint, (a, b) in slices.items():
            assert np.abs(tau[:, a:b]).max() <= bounds[joint] * (1 + 1e-9)
            assert np.allclose(f[f"joints/{joint}/torque"], tau[:, a:b], rtol=0, atol=0)


def test_solver_group_records_the_outcome_and_provenance(reach_file):
    with h5py.File(reach_file, "r") as f:
        s = f["solver"].attrs
        missing = [k for k in SOLVER_ATTRIBUTES if k not in s]
        assert not missing
        assert s["status"] == "Solve_Succeeded"
        assert bool(s["success"])
        assert int(s["iterations"]) > 0
        assert float(s["wall_time_s"]) > 0
        assert s["criterion"] == "1*effort"
        assert float(s["term_effort"]) == pytest.approx(float(s["objective"]), rel=1e-12)
        assert float(s["constraint_violation"]) <= 1e-8
        assert s["linear_solver"] == "mumps"
        assert json.loads(s["options"])["tol"] == 1e-8
        assert len(s["scenario_sha256"]) == 64
        assert s["scenario_sha256"] == f["scenario"].attrs["sha256"]


def test_every_dataset_has_a_unit(reach_file):
    without = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and "unit" not in obj.attrs:
            without.append(name)

    with h5py.File(reach_file, "r") as f:
        f.visititems(visit)
    assert not without


def test_unknown_criterion_is_one_line_naming_the_known_ones(tmp_path):
    out = tmp_path / "x.h5"
    proc = biooc_cli("solve", REACH, "--criterion", "nonsense", "-o", out)
    line = assert_one_line_error(proc, 2)
    assert "nonsense" in line
    for name in CRITERIA:
        assert name in line
    assert not out.exists()


def test_unreachable_target_fails_without_a_traceback(tmp_path):
    """A hand target 2 m away, beyond the reach of the arm: refused by the scenario's physical
    sanity checks before anything is built (bad input, exit code 2)."""
    text = REACH.read_text()
    old = "target: [0.05, 0.40, -0.15]"
    assert text.count(old) == 1
    scenario = tmp_path / "far.yaml"
    scenario.write_text(text.replace(old, "target: [2, 0, 0]"))
    out = tmp_path / "far.h5"
    proc = biooc_cli("solve", scenario, "--nodes", NODES, "-o", out)
    line = assert_one_line_error(proc, 2)
    assert "far.yaml" in line and "problem.final.points[0].target" in line
    assert "beyond the reach" in line
    assert not out.exists()


def test_compare_writes_one_result_per_criterion_and_a_table(tmp_path):
    out_dir = tmp_path / "cmp"
    proc = biooc_cli(
        "compare", FINGER, "--criteria", "effort,jerk", "--nodes", NODES, "-o", out_dir
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    for crit in ("effort", "jerk"):
        with h5py.File(out_dir / f"finger_grasp-{crit}.h5", "r") as f:
            assert f.attrs["kind"] == "optimal_control"
            assert f["solver"].attrs["criterion"] == f"1*{crit}"
    with (out_dir / "finger_grasp-compare.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["criterion"] for r in rows] == ["effort", "jerk"]
    columns = (
        "criterion",
        "status",
        "iterations",
        "wall_time_s",
        "objective",
        "value:effort",
        "value:jerk",
        "log_spiral_rms_m",
    )
    for row in rows:
        assert set(columns) <= set(row), sorted(row)
        assert row["status"] == "Solve_Succeeded"
        assert int(row["iterations"]) > 0
        assert float(row["wall_time_s"]) > 0
        assert float(row["log_spiral_rms_m"]) >= 0
    by = {r["criterion"]: r for r in rows}
    # each optimum's own criterion, evaluated afterwards, is its objective (the jerk's
    # objective adds its effort tie-break, effort_weight 1 x effort ~ 1.6e-05) ...
    assert float(by["effort"]["value:effort"]) == pytest.approx(
        float(by["effort"]["objective"]), rel=1e-9
    )
    tie_break = 1.0 * float(by["jerk"]["value:effort"])
    assert float(by["jerk"]["value:jerk"]) + tie_break == pytest.approx(
        float(by["jerk"]["objective"]), rel=1e-9
    )
    # ... and no other optimum does better on it. Not one run's numbers: measured effort
    # 8.54e-06 against the jerk optimum's 1.74e-05 and jerk 12.4 against 2.9e+04, while the
    # effort optima from 13 starts at N = 8 span 8.53e-06 to 1.20e-05 (tests/solve/test_solve.py)
    assert float(by["effort"]["value:effort"]) <= float(by["jerk"]["value:effort"])
    assert float(by["jerk"]["value:jerk"]) <= float(by["effort"]["value:jerk"])


def test_compare_without_a_scenario_runs_every_shipped_one_and_shares_builds(tmp_path, monkeypatch):
    """Without a scenario, compare runs COMPARE_SCENARIOS (two cheap ones here) as one job;
    on one worker, the criteria of a scenario share its build (built once per structure)."""
    import biooc.run.compare as run

    monkeypatch.setattr(run, "COMPARE_SCENARIOS", ("reach", "steering"))
    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    csv_path, ok = run.run_compare(
        None, ["effort", "jerk"], nodes=6, output=tmp_path, workers=1, quiet=True
    )
    assert ok
    with csv_path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["scenario"], r["criterion"]) for r in rows] == [
        ("reach", "effort"),
        ("reach", "jerk"),
        ("steering", "effort"),
        ("steering", "jerk"),
    ]
    assert [r["built"] for r in rows] == ["True", "False", "True", "False"]
    by = {(r["scenario"], r["criterion"]): r for r in rows}
    for scen in ("reach", "steering"):
        for own, other in (("effort", "jerk"), ("jerk", "effort")):
            row = by[(scen, own)]
            assert row["status"] == "Solve_Succeeded"
            assert float(row[f"value:{own}"]) == pytest.approx(float(row["objective"]), rel=1e-9)
            assert float(row[f"value:{own}"]) <= float(by[(scen, other)][f"value:{own}"])
            assert (tmp_path / f"{scen}-{own}.h5").is_file()


def test_solve_with_starts_writes_the_best_and_every_start(tmp_path):
    out = tmp_path / "reach.h5"
    proc = biooc_cli(
        "solve", SCENARIOS / "reach.yaml", "--nodes", "6", "--starts", "3", "--workers", "2",
        "-o", out,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "3 starts" in proc.stderr + proc.stdout
    with h5py.File(out, "r") as f:
        g = f["solver/starts"]
        assert list(g["seed"]) == [0, 1, 2]
        for key in ("seed", "success", "iterations", "objective", "wall_time_s", "status"):
            assert "unit" in g[key].attrs
        ok = np.asarray(g["success"], bool)
        objectives = np.asarray(g["objective"], float)
        assert ok.any()
        best = int(g.attrs["best_seed"])
        assert objectives[best] == objectives[ok].min()
        # the file is the best start's solve
        assert f["solver"].attrs["objective"] == pytest.approx(objectives[best], rel=1e-12)
        assert g.attrs["best"] == pytest.approx(objectives[ok].min(), rel=1e-12)
        assert 1 <= g.attrs["within_1_percent"] <= ok.sum()
        assert "sweep" not in f
    check = biooc_cli("check", out)
    assert check.returncode == 0, check.stdout + check.stderr
    report = biooc_cli("report", out, "-o", tmp_path / "site")
    assert report.returncode == 0, report.stderr
    page = (tmp_path / "site" / "reach.html").read_text()
    assert "<h2>Starts</h2>" in page and "within 1 % of the best" in page


def test_starts_must_be_in_range_and_exclude_init(tmp_path):
    proc = biooc_cli("solve", SCENARIOS / "reach.yaml", "--starts", "0", "-o", tmp_path / "r.h5")
    assert "--starts" in assert_one_line_error(proc, 2)
    previous = tmp_path / "previous.h5"
    previous.write_bytes(b"not read: refused before")
    args = ["--starts", "2", "--init", previous, "-o", tmp_path / "r.h5"]
    proc = biooc_cli("solve", SCENARIOS / "reach.yaml", *args)
    assert "solver.starts" in assert_one_line_error(proc, 2)
    assert not (tmp_path / "r.h5").exists()


def test_the_stored_scenario_says_the_n_it_was_solved_at(tmp_path):
    """``--nodes 6``: the result has 7 time points and its resolved scenario says steps 6."""
    import yaml

    from biooc.results.read import read_result

    out = tmp_path / "reach.h5"
    proc = biooc_cli("solve", SCENARIOS / "reach.yaml", "--nodes", "6", "-o", out)
    assert proc.returncode == 0, proc.stderr
    stored = read_result(out)
    assert len(stored.time) == 7
    assert yaml.safe_load(stored.scenario.resolved)["problem"]["steps"] == 6
