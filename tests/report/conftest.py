"""Fixtures of the report tests: a compare run and one report site of it with every shipped
result and the muscle examples (``example_results`` of tests/conftest.py)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
EVIL = "<script>alert(1)</script>"


def biooc_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "biooc", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.fixture(scope="session")
def compare_dir(tmp_path_factory) -> Path:
    """``biooc compare`` of the finger grasp, effort against torque change, 10 steps."""
    out = tmp_path_factory.mktemp("compare") / "finger"
    proc = biooc_cli(
        "compare",
        SCENARIOS / "finger_grasp.yaml",
        "--criteria",
        "effort,torque_change",
        "--nodes",
        "10",
        "-o",
        out,
    )
    assert proc.returncode == 0, proc.stderr
    return out


def make_evil(source: Path, target: Path) -> Path:
    """A copy of a result whose scenario name, description and text hold HTML."""
    shutil.copyfile(source, target)
    with h5py.File(target, "r+") as f:
        f.attrs["scenario_name"] = f"evil{EVIL}"
        attrs = dict(f["scenario"].attrs)
        text = f["scenario"][()].decode()
        del f["scenario"]
        f["scenario"] = f"# {EVIL}\n" + text
        attrs["resolved"] = attrs["resolved"].replace(
            "description:", f"description: '{EVIL} & <b>bold</b>'\nold_description:", 1
        )
        f["scenario"].attrs.update(attrs)
    return target


@pytest.fixture(scope="session")
def report_site(
    tmp_path_factory, shipped_results, compare_dir, example_results, activation_dynamics_result
):
    """The report of every shipped result, the compare run, the muscle examples, arm_lift with
    activation dynamics and one result with HTML in its scenario strings. Returns (site
    directory, result paths, build seconds)."""
    import time

    from biooc.report.site import build_site

    tmp = tmp_path_factory.mktemp("report")
    evil = make_evil(shipped_results["reach"], tmp / "evil.h5")
    paths = [
        *shipped_results.values(),
        *sorted(compare_dir.glob("*.h5")),
        *example_results.values(),
        activation_dynamics_result,
        evil,
    ]
    start = time.perf_counter()
    site = build_site(paths, tmp / "site", workers=2)  # as `biooc report` on 2 cores
    return site, paths, time.perf_counter() - start
