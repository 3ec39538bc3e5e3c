"""NaN, Inf, broken shapes and huge declared datasets in result files (issue 15.3): one
"sound result" predicate (:mod:`biooc.results.sound`) used by check (a problem, exit 1),
report, export, ``solve --init`` (one line, exit 2) and the sweep's resume (the task runs
again); and a property-based corpus of mutated result files on which every reader gives
a located :class:`ResultError` or works, never another exception."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from biooc.errors import ResultError
from tests.cli.test_cli import PENDULUM, SCENARIOS, assert_one_line_error, biooc_cli

REACH = SCENARIOS / "reach.yaml"


@pytest.fixture(scope="module")
def sound_results(tmp_path_factory) -> dict[str, Path]:
    """A reach optimum at N = 6 and a short pendulum simulation."""
    from biooc.run.simulate import run_simulation
    from biooc.run.solve import run_solve

    tmp = tmp_path_factory.mktemp("sound")
    reach, pendulum = tmp / "reach.h5", tmp / "pendulum.h5"
    run_solve(REACH, output=reach, nodes=6, quiet=True)
    run_simulation(PENDULUM, output=pendulum, duration=0.1, quiet=True)
    return {"reach": reach, "pendulum": pendulum}


def _nan_in_q(f):
    q = f["q"][()]
    q[3, 5] = np.nan
    f["q"][...] = q


def _all_nan_q(f):
    f["q"][...] = np.nan


def _nan_time_step(f):
    t = f["time"][()]
    t[2] = np.nan
    f["time"][...] = t


def _zero_time_step(f):
    t = f["time"][()]
    t[2] = t[1]
    f["time"][...] = t


def _inf_control(f):
    tau = f["controls/tau"][()]
    tau[0, 0] = np.inf
    f["controls/tau"][...] = tau


def _huge_sparse_dataset(f):
    # a few kB on disk, 275 GB when read
    f["diagnostics"].create_dataset("huge", shape=(2**35,), dtype="f8", chunks=(1024,))


def _q_of_another_shape(f):
    q = f["q"][()]
    del f["q"]
    f["q"] = q[:, :-1]


def _nan_objective(f):
    f["solver"].attrs["objective"] = np.nan


MUTATIONS = {
    "one NaN in q": (_nan_in_q, "dataset q has 1 NaN or Inf value"),
    "all-NaN q": (_all_nan_q, "NaN or Inf values"),
    "a NaN time step": (_nan_time_step, "dataset time has 1 NaN or Inf value"),
    "a zero time step": (_zero_time_step, "time is not strictly increasing"),
    "Inf in a control": (_inf_control, "dataset controls/tau has 1 NaN or Inf value"),
    "a huge sparse dataset": (_huge_sparse_dataset, "dataset diagnostics/huge declares"),
    "q of another shape": (_q_of_another_shape, "dataset q has shape"),
    "a NaN objective": (_nan_objective, "attribute objective of /solver is nan, not finite"),
}


def _mutated(source: Path, tmp_path: Path, mutate) -> Path:
    path = tmp_path / "mutated.h5"
    shutil.copyfile(source, path)
    with h5py.File(path, "a") as f:
        mutate(f)
    return path


def _invoke(*args):
    """``biooc ARGS`` in this process (CliRunner; the real process is tested below)."""
    from typer.testing import CliRunner

    from biooc.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_check_reports_an_unsound_file_as_a_problem(case, sound_results, tmp_path):
    mutate, words = MUTATIONS[case]
    path = _mutated(sound_results["reach"], tmp_path, mutate)
    result = _invoke("check", path)
    assert result.exit_code == 1, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    problems = [line for line in result.stdout.splitlines() if ": problem: " in line]
    assert problems and any(words in line for line in problems), result.stdout


def test_a_real_process_check_and_report_of_an_unsound_file(sound_results, tmp_path):
    path = _mutated(sound_results["reach"], tmp_path, _nan_in_q)
    proc = biooc_cli("check", path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"{path}: problem: dataset q has 1 NaN or Inf value" in proc.stdout
    line = assert_one_line_error(biooc_cli("report", path, "-o", tmp_path / "site"), 2)
    assert f"{path}: unsound result: dataset q has 1 NaN or Inf value" in line
    assert not (tmp_path / "site").exists()


@pytest.mark.parametrize("case", sorted(MUTATIONS))
@pytest.mark.parametrize("command", ["report", "export", "init"])
def test_readers_refuse_an_unsound_file_in_one_line(case, command, sound_results, tmp_path):
    mutate, words = MUTATIONS[case]
    path = _mutated(sound_results["reach"], tmp_path, mutate)
    before = {p.name for p in tmp_path.iterdir()}
    args = {
        "report": ["report", path, "-o", tmp_path / "site"],
        "export": ["export", path, "--format", "csv"],
        "init": ["solve", REACH, "--nodes", "6", "--init", path, "-o", tmp_path / "r.h5"],
    }[command]
    result = _invoke(*args)
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit | None)
    [line] = result.stderr.splitlines()
    assert line.startswith(f"error: {path}: unsound result: ")
    assert words in line
    assert {p.name for p in tmp_path.iterdir()} == before  # nothing written


def test_a_sound_file_passes(sound_results):
    from biooc.results.read import read_unsound_reasons

    for path in sound_results.values():
        assert read_unsound_reasons(path) == []
        assert biooc_cli("check", path).returncode == 0


def test_sweep_resume_solves_an_unsound_result_again(tmp_path):
    """A task's result with one NaN in q is not trusted: outcome_from_file gives None, so
    the task runs again instead of being copied to best/."""
    from biooc.sweep.spec import load_sweep
    from biooc.sweep.tasks import expand_sweep, outcome_from_file, run_task

    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"biooc_sweep: 1\nname: s\nscenarios: [{REACH}]\nnodes: 6\n")
    [task] = expand_sweep(load_sweep(sweep))
    out = run_task(task)
    assert out.success, out.error
    path = tmp_path / "task.h5"
    path.write_bytes(out.result)
    assert outcome_from_file(task, path) is not None
    with h5py.File(path, "a") as f:
        _nan_in_q(f)
    assert outcome_from_file(task, path) is None


# ----------------------------------------------------------------------------- corpus

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

odd_numbers = st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -1.0, 1e308, -1e-308, 1e30])


@st.composite
def result_mutations(draw):
    """(dataset path or None for an attribute, action, value) applied to a result."""
    action = draw(st.sampled_from(["value", "fill", "truncate", "drop", "attribute", "huge"]))
    return action, draw(st.integers(min_value=0, max_value=10**6)), draw(odd_numbers)


def _apply(f, action: str, pick: int, value: float) -> None:
    names: list[str] = []
    f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    numeric = [n for n in names if f[n].dtype.kind == "f" and f[n].size]
    name = numeric[pick % len(numeric)]
    ds = f[name]
    if action == "value":
        a = ds[()]
        a.flat[pick % a.size] = value
        ds[...] = a
    elif action == "fill":
        ds[...] = value
    elif action == "truncate":
        a = ds[()]
        del f[name]
        f[name] = a[: max(a.shape[0] // 2, 1)] if a.ndim else a
    elif action == "drop":
        del f[name]
    elif action == "attribute":
        groups = ["/", "diagnostics", "solver"][: 3 if "solver" in f else 2]  # simulation: 2
        g = f[groups[pick % len(groups)]]
        keys = [k for k, v in g.attrs.items() if np.asarray(v).dtype.kind == "f"]
        if keys:
            g.attrs[keys[pick % len(keys)]] = value
    else:
        f.create_dataset(f"extra{pick}", shape=(2**33, 4), dtype="f8", chunks=(256, 4))


@SETTINGS
@given(mutation=result_mutations(), which=st.sampled_from(["reach", "pendulum"]))
def test_mutated_results_give_result_errors_or_problems_only(
    mutation, which, sound_results, tmp_path_factory
):
    from biooc.report.export import export_result
    from biooc.results.checks import check_result
    from biooc.results.read import read_unsound_reasons

    tmp = tmp_path_factory.mktemp("mutant")
    path = tmp / "m.h5"
    shutil.copyfile(sound_results[which], path)
    with h5py.File(path, "a") as f:
        _apply(f, *mutation)
    reasons = read_unsound_reasons(path)
    try:
        report = check_result(path)
    except ResultError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
    else:
        assert bool(reasons) <= (not report.sound)  # unsound is never called sound
    try:
        export_result(path, "csv", tmp / "m.csv")
    except ResultError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        assert not (tmp / "m.csv").exists()
    else:
        assert not reasons
