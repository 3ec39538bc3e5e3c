"""The muscle examples E1 and E2 as ``biooc simulate`` scenarios (scenarios/examples/)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from biooc.examples.scenario import is_example_file, load_example
from biooc.run.simulate import run_simulation
from tests.cli.test_cli import assert_one_line_error, biooc_cli

EXAMPLES = Path(__file__).resolve().parents[2] / "scenarios" / "examples"


@pytest.mark.parametrize("name", ["e1a", "e1b_mass", "e1b_gearing"])
def test_e1_scenarios_are_energy_consistent(tmp_path, name):
    out = run_simulation(EXAMPLES / f"{name}.yaml", output=tmp_path / "v.h5", quiet=True)
    # fixed-step RK4 diverges on e1b_mass's stiff contractile dynamics at this step (a
    # SimulationError, exit 1 on the command line); the adaptive DOP853 runs everywhere
    rk4 = run_simulation(
        EXAMPLES / f"{name}.yaml", output=tmp_path / "r.h5", integrator="dop853", quiet=True
    )
    with h5py.File(out) as f, h5py.File(rk4) as g:
        assert f.attrs["kind"] == "muscle_example" and f.attrs["integrator"] == "variational"
        for ds in ("time", "coordinates", "muscle/force", "diagnostics/energy_error"):
            assert "unit" in f[ds].attrs
        e_var = np.max(np.abs(f["diagnostics/energy_error"][:]))
        e_rk4 = np.max(np.abs(g["diagnostics/energy_error"][:]))
        # the stored error is the energy balance recomputed from the stored series
        E, W = f["diagnostics/energy_total"][:], f["diagnostics/muscle_work"][:]
        assert np.max(np.abs(np.diff(E) - W - f["diagnostics/energy_error"][:])) <= 1e-15
        lift = f["coordinates"][-1, 0] - f["coordinates"][0, 0]
    print(
        f"\n{name}: max|Echec| variational {e_var:.2e} J, dop853 {e_rk4:.2e} J; lift {lift:.4f} m"
    )
    assert e_var <= 1e-10
    assert e_rk4 >= 1e3 * e_var
    assert lift > 0.005  # the muscle lifts the mass


def test_e2a_scenario_conserves_angular_momentum_balance(tmp_path):
    out = run_simulation(EXAMPLES / "e2a.yaml", output=tmp_path / "e2.h5", duration=0.1, quiet=True)
    with h5py.File(out) as f:
        L = f["diagnostics/angular_momentum"][:]
        Lchec = f["diagnostics/angular_momentum_error"][:]
        assert f["coordinates"].shape == (1001, 12)
    assert np.max(np.linalg.norm(Lchec, axis=1)) <= 1e-10 * max(np.abs(L).max(), 1e-3)


def test_example_files_are_recognised_and_scenarios_are_not():
    assert all(is_example_file(p) for p in EXAMPLES.glob("*.yaml"))
    assert not is_example_file(EXAMPLES.parent / "pendulum3.yaml")
    for p in EXAMPLES.glob("*.yaml"):
        assert load_example(p).spec.simulation.n_steps >= 1


def test_bad_example_file_is_one_located_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "biooc: 1\nname: bad\nexample: {kind: point_mass, mass: -1, gearing: 1}\n"
        "simulation: {dt: 1.0e-3, duration: 0.1}\n"
    )
    line = assert_one_line_error(biooc_cli("simulate", bad, "-o", tmp_path / "x.h5"), 2)
    assert f"{bad}:3:" in line and "example.mass" in line
    assert not (tmp_path / "x.h5").exists()
    bad.write_text(
        "biooc: 1\nname: bad\nexample: {kind: point_mass, gearng: 1}\n"
        "simulation: {dt: 1.0e-3, duration: 0.1}\n"
    )
    line = assert_one_line_error(biooc_cli("simulate", bad), 2)
    assert "did you mean 'gearing'" in line


def test_result_stores_the_settings_that_ran(tmp_path):
    from biooc.examples.scenario import ExampleScenario

    out = run_simulation(
        EXAMPLES / "e1a.yaml", output=tmp_path / "r.h5", integrator="rk4", duration=0.1, quiet=True
    )
    with h5py.File(out) as f:
        import yaml

        spec = ExampleScenario.model_validate(yaml.safe_load(f["scenario"].attrs["resolved"]))
        assert f["time"][-1] == pytest.approx(0.1)
    assert spec.simulation.integrator == "rk4" and spec.simulation.duration == 0.1
    line = assert_one_line_error(
        biooc_cli(
            "simulate", EXAMPLES / "e1a.yaml", "--duration", "0.0015", "-o", tmp_path / "x.h5"
        ),
        2,
    )
    assert "whole number of steps" in line and not (tmp_path / "x.h5").exists()


def test_check_recomputes_example_results(tmp_path):
    import shutil

    from biooc.run.check import run_check

    files = [
        run_simulation(EXAMPLES / "e1a.yaml", output=tmp_path / "v.h5", quiet=True),
        run_simulation(
            EXAMPLES / "e1a.yaml", output=tmp_path / "r.h5", integrator="rk4", quiet=True
        ),
        run_simulation(EXAMPLES / "e2a.yaml", output=tmp_path / "a.h5", duration=0.05, quiet=True),
    ]
    lines: list[str] = []
    assert run_check(files, echo=lines.append), lines
    assert all(": sound (" in line for line in lines)
    # an altered force, an altered energy error: each is a problem
    for dataset, row in (("muscle/force", 100), ("diagnostics/energy_error", 7)):
        bad = tmp_path / f"bad-{row}.h5"
        shutil.copy(files[0], bad)
        with h5py.File(bad, "r+") as f:
            f[dataset][row] += 1e-6
        lines = []
        assert not run_check([bad], echo=lines.append)
        assert any(dataset in line or "energy_error" in line for line in lines), lines
