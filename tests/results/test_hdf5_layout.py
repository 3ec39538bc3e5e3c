"""The HDF5 result layout of ``biooc simulate`` (module docstring of biooc.results.hdf5).

Each shipped scenario is run twice, through the library and through the CLI, and the file is
checked against the documented layout and, independently of the library's diagnostics, by
quantities recomputed with numpy from ``q``, ``p`` and the ``model`` group alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from datetime import datetime
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import biooc
from biooc.cli import app
from biooc.errors import ResultError
from biooc.run.simulate import run_simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

# (id, scenario file, integrator override, duration in s, dt in s, joints with loads)
CASES = [
    ("pendulum3-variational", "pendulum3.yaml", None, 0.2, 0.01, set()),
    ("pendulum3-rk4", "pendulum3.yaml", "rk4", 0.2, 0.01, set()),
    ("pyramids_cardan", "pyramids_cardan.yaml", None, 0.5, 0.05, {"float", "cardan"}),
]
ROUTES = ("library", "cli")
ROUND_OFF = 1e-12


def _simulate(route: str, scenario: Path, out: Path, integrator: str | None, duration: float):
    if route == "library":
        return run_simulation(
            scenario, output=out, integrator=integrator, duration=duration, quiet=True
        )
    args = ["simulate", str(scenario), "-o", str(out), "--duration", str(duration)]
    if integrator:
        args += ["--integrator", integrator]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out


PARAMS = [pytest.param((c, r), id=f"{c[0]}-{r}") for c in CASES for r in ROUTES]


def only(*case_ids: str):
    """Run a test on the results of these cases only (the module-scoped files are shared)."""
    return pytest.mark.parametrize(
        "result", [p for p in PARAMS if p.values[0][0][0] in case_ids], indirect=True
    )


@pytest.fixture(scope="module", params=PARAMS)
def result(request, tmp_path_factory):
    """(case, open h5py.File) of one scenario run through one route."""
    case, route = request.param
    _, name, integrator, duration, _, _ = case
    out = tmp_path_factory.mktemp(f"{case[0]}-{route}") / "result.h5"
    path = _simulate(route, SCENARIOS / name, out, integrator, duration)
    assert Path(path) == out
    with h5py.File(out, "r") as f:
        yield case, f


def _joints(f: h5py.File) -> list[dict]:
    return json.loads(f["model/joints"][()])


def _bodies(f: h5py.File) -> list[str]:
    return [b.decode() for b in f["model/bodies"][()]]


def _blocks(f: h5py.File, name: str) -> np.ndarray:
    """A (N+1, K, 4, 3) view of q or p: per body phi, d1, d2, d3."""
    x = np.asarray(f[name])
    return x.reshape(x.shape[0], -1, 4, 3)


def _angle_columns(joint: dict) -> int:
    # the angle of a free joint is its rotation (3 angles, rad); its translation is in q
    return 3 if joint["type"] == "free" else joint["n_dof"]


def test_root_attributes(result):
    case, f = result
    assert f.attrs["biooc_version"] == biooc.__version__
    assert f.attrs["scenario_name"] == Path(case[1]).stem
    assert f.attrs["kind"] == "simulation"
    assert f.attrs["integrator"] == (case[2] or "variational")
    created = datetime.fromisoformat(f.attrs["created"])
    assert created.tzinfo is not None


def test_scenario_text_and_hash(result):
    case, f = result
    sc = f["scenario"]
    assert sc[()].decode() == (SCENARIOS / case[1]).read_text()
    resolved = sc.attrs["resolved"]
    assert sc.attrs["sha256"] == hashlib.sha256(resolved.encode()).hexdigest()
    assert sc.attrs["variant"] == ""


def test_every_dataset_has_a_unit(result):
    _, f = result
    missing = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            unit = obj.attrs.get("unit", "")
            if not isinstance(unit, str) or not unit.strip():
                missing.append(name)

    f.visititems(visit)
    assert not missing, f"datasets without a unit: {missing}"


def test_dataset_shapes(result):
    case, f = result
    *_, duration, dt, actuated = case
    N = round(duration / dt)
    bodies, joints = _bodies(f), _joints(f)
    K = len(bodies)
    assert f["model/mass"].shape == (K,)
    assert f["model/inertia"].shape == (K, 3)
    assert f["model/gravity"].shape == (3,)
    assert f["model/reference_point"].shape == (3,)

    assert f["time"].shape == (N + 1,)
    t = np.asarray(f["time"])
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), dt, rtol=1e-12)
    assert t[-1] == pytest.approx(duration, rel=1e-12)
    assert f["q"].shape == (N + 1, 12 * K)
    assert f["p"].shape == (N + 1, 12 * K)
    # 6 internal constraints per body, 6 - r_J per joint
    m = 6 * K + sum(6 - j["n_dof"] for j in joints)
    assert f["multipliers"].shape == (N + 1, m)

    assert set(f["bodies"]) == set(bodies)
    for b in bodies:
        assert f[f"bodies/{b}/com"].shape == (N + 1, 3)

    assert set(f["joints"]) == {j["name"] for j in joints}
    for j in joints:
        g = f[f"joints/{j['name']}"]
        assert g.attrs["type"] == j["type"]
        assert g["angle"].shape == (N + 1, _angle_columns(j))
        if j["name"] in actuated:
            assert g["torque"].shape == (N, j["n_dof"])
        else:
            assert "torque" not in g
        if j["type"] == "free":
            assert "reaction_force" not in g
            assert "reaction_torque" not in g
        else:
            assert g["reaction_force"].shape == (N + 1, 3)
            assert g["reaction_torque"].shape == (N + 1, 3)

    d = f["diagnostics"]
    for name in ("energy_kinetic", "energy_potential", "energy_total", "constraint_residual"):
        assert d[name].shape == (N + 1,), name
    assert d["angular_momentum"].shape == (N + 1, 3)
    assert d["momentum_residual"].shape == (N, 3)
    for name in ("wall_time_s", "steps_per_second"):
        assert d.attrs[name] >= 0


@only("pyramids_cardan")
def test_torques_are_the_scenario_loads(result):
    _, f = result
    # the body torque on pyramid 1 is constant; the cardan torque is a sine of 0.1 Hz
    tau = np.asarray(f["joints/float/torque"])
    np.testing.assert_array_equal(tau, np.tile([0, 0, 0, 0.002, 0.001, 0.003], (len(tau), 1)))
    cardan = np.asarray(f["joints/cardan/torque"])
    assert np.all(np.abs(cardan) <= np.array([0.003, 0.002]) + 1e-15)


def test_maxima_attributes_match_datasets(result):
    _, f = result
    d = f["diagnostics"]
    assert d.attrs["max_constraint_residual"] == np.max(d["constraint_residual"])
    assert d.attrs["max_momentum_residual"] == np.max(np.abs(d["momentum_residual"]))


def test_centres_of_mass_are_the_phi_blocks(result):
    _, f = result
    q = _blocks(f, "q")
    for k, b in enumerate(_bodies(f)):
        np.testing.assert_array_equal(f[f"bodies/{b}/com"], q[:, k, 0, :])


def test_constraints_recomputed_from_q(result):
    _, f = result
    q = _blocks(f, "q")
    phi, D = q[:, :, 0, :], q[:, :, 1:, :]
    internal = np.einsum("nkia,nkja->nkij", D, D) - np.eye(3)
    assert np.abs(internal).max() < ROUND_OFF
    index = {b: k for k, b in enumerate(_bodies(f))}

    def point(body, X):
        if body == "ground":
            return np.asarray(X)
        k = index[body]
        return phi[:, k] + np.einsum("i,nia->na", X, D[:, k])

    for j in _joints(f):
        if j["type"] == "free":
            continue
        gap = point(j["parent"], j["point_parent_m"]) - point(j["child"], j["point_child_m"])
        assert np.abs(gap).max() < ROUND_OFF, j["name"]
    assert np.max(f["diagnostics/constraint_residual"]) < ROUND_OFF


def test_energies_recomputed_from_q(result):
    _, f = result
    phi = _blocks(f, "q")[:, :, 0, :]
    mass, gravity = np.asarray(f["model/mass"]), np.asarray(f["model/gravity"])
    V = -np.einsum("k,nka,a->n", mass, phi, gravity)
    d = f["diagnostics"]
    np.testing.assert_allclose(d["energy_potential"], V, rtol=0, atol=ROUND_OFF)
    T = np.asarray(d["energy_kinetic"])
    assert np.all(T >= 0)
    np.testing.assert_allclose(d["energy_total"], T + V, rtol=0, atol=ROUND_OFF)


def test_angular_momentum_recomputed_from_p(result):
    # L = sum over bodies of (phi - x0) x p_phi + sum_i d_i x p_di
    _, f = result
    q, p = _blocks(f, "q"), _blocks(f, "p")
    x0 = np.asarray(f["model/reference_point"])
    L = np.cross(q[:, :, 0] - x0, p[:, :, 0]).sum(axis=1)
    L += np.cross(q[:, :, 1:], p[:, :, 1:]).sum(axis=(1, 2))
    np.testing.assert_allclose(f["diagnostics/angular_momentum"], L, rtol=0, atol=ROUND_OFF)


@only("pendulum3-variational", "pendulum3-rk4")
def test_pivot_reaction_at_release_is_not_the_weight(result):
    _, f = result
    weight = np.asarray(f["model/mass"]).sum() * -np.asarray(f["model/gravity"])
    force = np.asarray(f["joints/pivot/reaction_force"][0])
    # released at rest: no velocity, but the chain accelerates, so the pivot does not carry
    # the full weight; it still pulls the chain upwards
    assert force[2] > 0
    assert np.linalg.norm(force - weight) > 0.1 * np.linalg.norm(weight)
    assert force[0] == pytest.approx(0, abs=ROUND_OFF)  # planar motion in the e2-e3 plane


# ----------------------------------------------------------------------------- writing


def test_result_file_is_readable_as_umask_allows(tmp_path):
    out = run_simulation(
        SCENARIOS / "pendulum3.yaml", output=tmp_path / "r.h5", duration=0.02, quiet=True
    )
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask


def test_failed_write_keeps_the_earlier_result(tmp_path, monkeypatch):
    import biooc.results.hdf5 as hdf5

    out = tmp_path / "r.h5"
    out.write_bytes(b"an earlier result")

    def broken(f, *args):
        f.attrs["kind"] = "simulation"
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(hdf5, "_fill", broken)
    with pytest.raises(ResultError, match="No space left on device"):
        run_simulation(SCENARIOS / "pendulum3.yaml", output=out, duration=0.02, quiet=True)
    assert out.read_bytes() == b"an earlier result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]
