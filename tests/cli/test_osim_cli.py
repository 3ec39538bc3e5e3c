"""``biooc import`` and imported models on the command line (issue 18): the explicit model
section equals the import, unsupported elements exit 2 with one line, and the .sto export of
an arm26 result plays back in OpenSim (with the optional ``opensim`` package)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from biooc.report.export import read_sto
from biooc.scenario.load import load_scenario
from tests.scenario.test_osim import ARM26, POINTS_AND_CYLINDERS, _renamed

ROOT = Path(__file__).resolve().parents[2]
PLAYBACK_JUMP_DEG = 2.5
"""deg: rows within this of a jump of OpenSim's own length (BIClong -1.7 mm at r_shoulder_elev
31.27 deg, where its scapula point enters BIClonghh; TRIlong +1.9 mm at 41.61 deg, where
TRIlongglen's tangent points reach its end; models/README.md) are held to
:data:`NEAR_JUMP_BOUND` only: biooc's paths fade there (over 29.2-31.27 and 40.6-42.6 deg),
and no continuous path is within 1 mm of a jump on both sides of it."""
NEAR_JUMP_BOUND = 2.5e-3
"""m: OpenSim's jump plus 0.5 mm."""
ARM26_REACH = ROOT / "scenarios" / "arm26_reach.yaml"


def biooc(*args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "biooc", *map(str, args)],
        capture_output=True, text=True, cwd=cwd, timeout=timeout,
    )  # fmt: skip


def test_import_writes_the_model_the_scenario_imports(tmp_path):
    out = tmp_path / "arm26_model.yaml"
    proc = biooc("import", ARM26, "-o", out)
    assert proc.returncode == 0, proc.stderr
    warnings = proc.stderr.strip().splitlines()
    assert (
        len(warnings) == 1
        and warnings[0].startswith("warning: dropped")
        and "markers" in warnings[0]
    )
    text = out.read_text()
    assert "# arm26.osim:" in text  # the sources of the numbers
    scenario = yaml.safe_load(ARM26_REACH.read_text())
    scenario["model"] = yaml.safe_load(text)["model"]
    explicit = tmp_path / "explicit.yaml"
    explicit.write_text(yaml.safe_dump(scenario, sort_keys=False))
    imported = load_scenario(ARM26_REACH).spec.model
    assert load_scenario(explicit).spec.model == imported


def test_import_to_standard_output():
    proc = biooc("import", ARM26)
    assert proc.returncode == 0, proc.stderr
    assert yaml.safe_load(proc.stdout)["model"]["bodies"][0]["name"] == "r_humerus"


@pytest.mark.parametrize(
    ("tag", "name", "new_tag"),
    [
        ("CustomJoint", "r_shoulder", "EllipsoidJoint"),
        ("Thelen2003Muscle", "TRIlat", "McKibbenActuator"),
    ],
)
def test_unsupported_joint_or_muscle_exits_2_with_one_line(tmp_path, tag, name, new_tag):
    bad = tmp_path / "bad.osim"
    bad.write_text(_renamed(tag, name, new_tag))
    line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if f"<{new_tag} " in t)
    scenario = yaml.safe_load(ARM26_REACH.read_text())
    scenario["model"] = {"osim": "bad.osim"}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(scenario))
    for args in (("import", bad), ("solve", tmp_path / "bad.yaml", "-o", tmp_path / "x.h5")):
        proc = biooc(*args)
        assert proc.returncode == 2, proc.stderr
        err = [ln for ln in proc.stderr.splitlines() if not ln.startswith("warning:")]
        assert len(err) == 1 and "Traceback" not in proc.stderr
        assert f'<{new_tag} name="{name}">' in err[0] and f"bad.osim:{line}:" in err[0]


def test_sto_export_names_the_opensim_coordinates(tmp_path, shipped_results):
    result = shipped_results["arm26_reach"]
    out = tmp_path / "arm26.sto"
    proc = biooc("export", result, "--format", "sto", "-o", out)
    assert proc.returncode == 0, proc.stderr
    header, labels, values = read_sto(out)
    assert header["inDegrees"] == "no"
    assert labels[:3] == ["time", "r_shoulder_elev", "r_elbow_flex"]
    with h5py.File(result) as f:
        for k, joint in enumerate(("r_shoulder", "r_elbow")):  # scale 1, offset 0 in arm26
            assert values[:, 1 + k] == pytest.approx(f["joints"][joint]["angle"][:, 0], abs=1e-15)


def test_sto_plays_back_in_opensim(tmp_path, shipped_results):
    """OpenSim reads the export with its own TimeSeriesTable and, row by row on the original
    model, gives the stored muscle lengths (in a process of its own: opensim's bundled CasADi
    clashes with biooc's)."""
    probe = subprocess.run([sys.executable, "-c", "import opensim"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("the optional extra biooc[opensim] (the opensim package) is absent")
    result = shipped_results["arm26_reach"]
    out = tmp_path / "arm26.sto"
    assert biooc("export", result, "--format", "sto", "-o", out).returncode == 0
    proc = subprocess.run(
        [sys.executable, "-m", "biooc.bench.osim", "--model", ARM26, "--playback", out,
         "--jump-deg", str(PLAYBACK_JUMP_DEG)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    played = json.loads(proc.stdout.strip().splitlines()[-1])
    assert played["in_degrees"] is False
    worst, near = {}, {}
    with h5py.File(result) as f:
        for name, lengths in played["lengths"].items():
            stored = f["muscles"][name]["length"][()]
            assert len(lengths) == len(stored)
            ok = np.array([name not in jumps for jumps in played["opensim_discontinuous"]])
            error = np.abs(np.asarray(lengths) - stored)
            worst[name] = float(error[ok].max())
            near[name] = float(error[~ok].max(initial=0.0))
    assert set(worst) == {"TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"}
    for name in POINTS_AND_CYLINDERS:
        assert near[name] == 0.0, near  # OpenSim's paths of points and cylinders do not jump
    for name in worst:
        assert worst[name] < 1e-3, worst
        assert near[name] < NEAR_JUMP_BOUND, near


ARM26_BEST_KNOWN = 0.531521
"""Objective of arm26_reach at N = 40 (scenario as shipped, inscribed-sphere ellipsoids,
TRIlongglen on its quadrant), the best of 16 starts (`python -m biooc.bench --starts-table
16 --problems arm26_reach`, 2026-12-23, second session): seeds 1, 3 and 12, Solve_Succeeded
after 48-65 iterations; 7 starts end at 0.540265."""


@pytest.mark.slow
def test_arm26_reach_full_resolution(tmp_path):
    """The shipped N = 40 solve succeeds, `biooc check` finds it sound, `biooc report`
    accepts it, and its objective is no worse than the best known plus 5 %."""
    out = tmp_path / "arm26_reach.h5"
    proc = biooc("solve", ARM26_REACH, "-o", out, timeout=3600)
    assert proc.returncode == 0, proc.stderr
    assert "Solve_Succeeded" in proc.stdout + proc.stderr
    assert biooc("check", out).returncode == 0
    assert biooc("report", out, "-o", tmp_path / "report").returncode == 0
    with h5py.File(out) as f:
        assert f["solver"].attrs["status"] == "Solve_Succeeded"
        assert f["solver"].attrs["objective"] <= ARM26_BEST_KNOWN * 1.05
        for name in POINTS_AND_CYLINDERS:
            assert np.all(np.isfinite(f["muscles"][name]["length"][()]))


def test_muscles_command_refuses_a_model_without_the_thesis_elbow(tmp_path):
    proc = biooc("muscles", ARM26_REACH, "-o", tmp_path / "m.png")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    [err] = [ln for ln in proc.stderr.splitlines() if not ln.startswith("warning:")]
    assert "cardan joint named 'elbow'" in err and "r_elbow (revolute)" in err
