"""``biooc muscles`` and the muscles group that ``biooc solve`` writes, as a user meets them:
a real process, its exit code, its output and the files it writes."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from biooc.muscles.geometry import PATH_CASES
from biooc.results.hdf5 import MUSCLE_UNITS
from biooc.scenario.load import load_scenario
from tests.cli.test_cli import PENDULUM, SCENARIOS, assert_one_line_error, biooc_cli

ARM_LIFT = SCENARIOS / "arm_lift.yaml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# arm_lift keeps its fixed dt (0.02 s) under --nodes: at 8 steps (0.16 s) the lift is
# infeasible and `biooc solve` exits 1; 10 steps (0.2 s) solve in a few seconds
NODES = 10
PER_INTERVAL = ("activation", "force", "velocity", "fl", "fv")
PER_NODE = ("length", "path_kind")
PER_NODE_VECTOR = ("direction_origin", "direction_insertion")
MUSCLES = [m.name for m in load_scenario(ARM_LIFT).spec.model.muscles]


def test_muscles_prints_the_table_and_writes_a_png(tmp_path):
    out = tmp_path / "arm_lift-muscles.png"
    proc = biooc_cli("muscles", ARM_LIFT, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "moment arms at 90 deg flexion" in proc.stdout
    assert "Murray 1995" in proc.stdout
    lines = proc.stdout.splitlines()
    for name in MUSCLES:
        rows = [ln for ln in lines if ln.strip("│| ").startswith(name)]
        assert len(rows) == 3, name  # flexion, pronation and the length table
    assert "OFF" not in proc.stdout
    assert "no jumps in length or moment arm over the range" in proc.stdout
    assert f"wrote {out}" in proc.stdout.replace("\n", "")
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    assert out.stat().st_size > 10_000


def test_muscles_of_a_model_without_muscles_is_an_input_error(tmp_path):
    out = tmp_path / "none.png"
    proc = biooc_cli("muscles", PENDULUM, "-o", out)
    line = assert_one_line_error(proc, 2)
    assert "no muscles" in line
    assert not out.exists()


@pytest.fixture(scope="module")
def arm_lift_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("solve") / "arm_lift.h5"
    proc = biooc_cli("solve", ARM_LIFT, "--nodes", NODES, "--starts", "1", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return out


def test_solve_writes_the_muscles_group_with_units_and_shapes(arm_lift_file):
    with h5py.File(arm_lift_file, "r") as f:
        assert f["solver"].attrs["status"] == "Solve_Succeeded"
        group = f["muscles"]
        assert sorted(group) == sorted(MUSCLES)
        for name in MUSCLES:
            g = group[name]
            assert sorted(g) == sorted(MUSCLE_UNITS), name
            for key, (unit, _) in MUSCLE_UNITS.items():
                assert g[key].attrs["unit"] == unit, (name, key)
                assert g[key].attrs["description"], (name, key)
            for key in PER_INTERVAL:
                assert g[key].shape == (NODES,), (name, key)
            for key in PER_NODE:
                assert g[key].shape == (NODES + 1,), (name, key)
            kinds = np.asarray(g["path_kind"])
            assert set(kinds) <= {c.encode() for c in PATH_CASES}
            line = kinds == b"line"
            for key in PER_NODE_VECTOR:
                assert g[key].shape == (NODES + 1, 3), (name, key)
                norms = np.linalg.norm(g[key], axis=1)
                # unit along a straight path; a wrapping (smooth) path's gradient is a blend
                # of unit vectors where a bone's excess fades out or its two sides meet
                assert np.allclose(norms[line], 1, rtol=0, atol=1e-12), (name, key)
                assert np.allclose(norms, 1, rtol=0, atol=0.02), (name, key, norms)
            d_o, d_i = np.asarray(g["direction_origin"]), np.asarray(g["direction_insertion"])
            assert np.allclose(d_o[line], -d_i[line])
            act = np.asarray(g["activation"])
            assert act.min() >= 0 and act.max() <= 1
            assert np.asarray(g["force"]).min() >= 0
            length = np.asarray(g["length"])
            dt = float(f["time_step"][()])
            assert np.allclose(g["velocity"], np.diff(length) / dt, rtol=1e-12, atol=1e-15)
        units = {k: v[0] for k, v in MUSCLE_UNITS.items()}
        assert units["force"] == "N"
        assert units["length"] == "m"
        assert units["velocity"] == "m/s"
