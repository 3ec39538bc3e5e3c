"""The report site: its files, comparison pages, the geometry it draws, replacing an earlier
report and refusing to write over other directories."""

from __future__ import annotations

import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from biooc.errors import ResultError
from biooc.report.data import end_effector, load_result, muscle_endpoints
from biooc.report.geometry import body_mesh
from biooc.report.site import MARKER, build_site
from tests.report.conftest import biooc_cli


def test_site_layout(report_site):
    site, paths, seconds = report_site
    d = site.directory
    assert (d / "index.html").is_file() and (d / MARKER).is_file()
    assert (d / "plotly.min.js").stat().st_size > 1_000_000  # one shipped copy
    index = (d / "index.html").read_text()
    for p in paths:
        assert p.name in index
    for page in d.glob("*.html"):
        text = page.read_text()
        assert "https://" not in text and "http://" not in text  # offline: no CDN
        for ref in re.findall(r'(?:src|href)="([^"#]+)"', text):
            if ref.startswith("data:"):
                continue
            assert (d / ref).is_file(), f"{page.name}: missing {ref}"
        if page.name in ("index.html", "e1a.html", "e1a-rk4.html", "e2a.html"):
            continue  # the muscle examples' pages: tests/examples/test_pages.py
        if not page.name.startswith("compare-"):
            assert text.count("plotly.min.js") == 1
            for label in ("max momentum residual", "max constraint residual", "Scenario"):
                assert label in text, f"{page.name}: no {label!r}"
    shotput = (d / "shotput.html").read_text()
    for stem in ("angles", "torques", "muscles", "energy", "reactions", "momentum_residual",
                 "trajectory", "muscle_directions", "snapshots"):  # fmt: skip
        assert (d / "shotput" / f"{stem}.png").is_file()
        assert (d / "shotput" / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
        assert f"shotput/{stem}.png" in shotput
    assert "iterations" in shotput and "Solve_Succeeded" in shotput
    # a simulation has no muscles and no solver; its page still has the physics figures
    assert not (d / "pendulum3" / "muscles.png").exists()
    assert (d / "pendulum3" / "momentum_residual.png").is_file()
    print(f"report of {len(paths)} results built in {seconds:.1f} s")


def test_comparison_page_overlays_criteria(report_site, compare_dir):
    site, _, _ = report_site
    page = site.directory / "compare-finger_grasp.html"
    text = page.read_text()
    for crit in ("effort", "torque_change"):
        assert f"finger_grasp-{crit}.h5" in text
    assert "Every criterion on every result" in text  # from finger_grasp-compare.csv
    assert "log_spiral_rms_m" in text
    for stem in ("angles", "torques", "trajectory", "energy"):
        assert (site.directory / "compare-finger_grasp" / f"{stem}.png").is_file()
    index = (site.directory / "index.html").read_text()
    assert 'href="compare-finger_grasp.html"' in index


def test_muscle_lines_have_the_stored_lengths(shipped_results):
    """The 3D view's straight muscle lines (attachments recomputed from q, including the
    elbow-frame insertions of BRA and TRI) are as long as the stored path lengths where the
    path is straight, and no longer where it wraps."""
    data = load_result(shipped_results["shotput"])
    ends = muscle_endpoints(data)
    assert set(ends) == set(data.muscles)
    straight = 0
    with h5py.File(shipped_results["shotput"], "r") as f:
        kinds = {name: np.asarray(f[f"muscles/{name}/path_kind"]) for name in ends}
    for name, (xo, xi) in ends.items():
        chord, length = np.linalg.norm(xi - xo, axis=1), data.muscles[name].length
        line = kinds[name] == b"line"
        straight += int(line.sum())
        np.testing.assert_allclose(chord[line], length[line], rtol=1e-9, atol=1e-12)
        assert np.all(chord[~line] <= length[~line] + 1e-12)
    assert straight >= len(ends)


def test_bodies_and_end_effector_follow_the_result(shipped_results):
    data = load_result(shipped_results["finger_grasp"])
    label, path = end_effector(data)
    assert label == "distal point"  # the log spiral point
    target = data.problem["final"]["points"][0]["target"]
    np.testing.assert_allclose(path[-1], target, atol=1e-8)
    with h5py.File(shipped_results["finger_grasp"], "r") as f:
        com = f["bodies/proximal/com"][()]
    verts, faces = body_mesh(data, "proximal")
    assert faces.max() < verts.shape[1]
    # a cylinder's vertices are symmetric about its centre of mass
    np.testing.assert_allclose(verts.mean(axis=1), com, atol=1e-12)


def test_replacing_a_report_and_refusing_other_directories(tmp_path, shipped_results):
    out = tmp_path / "site"
    build_site([shipped_results["pendulum3"]], out)
    assert (out / "pendulum3.html").is_file()
    build_site([shipped_results["pyramids_cardan"]], out)  # an earlier report is replaced
    assert not (out / "pendulum3.html").exists()
    assert (out / "pyramids_cardan.html").is_file()
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    proc = biooc_cli("report", shipped_results["pendulum3"], "-o", other)
    assert proc.returncode == ResultError.exit_code
    assert "not empty" in proc.stderr.splitlines()[-1]
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    bogus = tmp_path / "bogus.h5"
    bogus.write_text("no")
    with pytest.raises(ResultError, match=r"bogus\.h5"):
        build_site([shipped_results["pendulum3"], bogus], tmp_path / "never")
    assert not (tmp_path / "never").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_report_cli_default_directory(tmp_path, shipped_results):
    src = tmp_path / "reach.h5"
    src.write_bytes(shipped_results["reach"].read_bytes())
    proc = biooc_cli("report", src)
    assert proc.returncode == 0, proc.stderr
    assert "reach.h5" in proc.stdout  # the console summary is still printed
    assert (tmp_path / "report" / "index.html").is_file()
    assert (tmp_path / "report" / "reach.html").is_file()


def test_pages_drawn_on_worker_processes_equal_those_drawn_here(tmp_path, shipped_results):
    """``build_site(workers=2)`` draws the result pages on spawned processes: the same files
    and the same HTML as in this process (the figures' bytes may differ: SVG and PNG
    metadata)."""
    paths = [shipped_results[k] for k in ("reach", "pendulum3")]
    here = build_site(paths, tmp_path / "here", workers=1)
    there = build_site(paths, tmp_path / "there", workers=2)
    assert here.n_figures == there.n_figures > 0

    def files(site):
        return sorted(str(p.relative_to(site.directory)) for p in site.directory.rglob("*"))

    assert files(here) == files(there)
    for page in here.pages:
        twin = there.directory / page.relative_to(here.directory)
        assert page.read_text() == twin.read_text(), page.name


def test_ctrl_c_during_a_report_on_workers_writes_nothing(tmp_path, shipped_results):
    """SIGINT while the workers draw: exit 130 with one line, no site and no temporary
    directory left, and no worker process left behind."""
    import signal
    import subprocess
    import sys
    import time

    paths = [shipped_results[k] for k in ("arm_lift", "shelf", "throw", "weight_lift")]
    out = tmp_path / "site"
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", "report", *map(str, paths), "-o", str(out),
         "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(tmp_path.glob(".site.*.tmp/*/*.png")):
        time.sleep(0.05)  # until the first figure is drawn
    assert any(tmp_path.glob(".site.*.tmp/*/*.png")), "no figure was drawn"
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    assert len(children) >= 2  # the workers (and the pool's resource tracker)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted (SIGINT)"
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    time.sleep(0.5)

    def alive(pid):  # a zombie nobody reaps in a container is not a running worker
        status = Path(f"/proc/{pid}/status")
        return status.exists() and "zombie" not in status.read_text()

    left = {pid: Path(f"/proc/{pid}/cmdline").read_bytes() for pid in children if alive(pid)}
    assert not left


def test_a_report_worker_killed_ends_with_one_line_and_writes_nothing(tmp_path, shipped_results):
    """A worker process killed mid-report (the OOM killer, say): one line naming the file
    whose page it drew, exit code 2, no site and no temporary directory."""
    import os
    import signal
    import subprocess
    import sys
    import time

    paths = [shipped_results[k] for k in ("arm_lift", "shelf", "throw", "weight_lift")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "biooc", "report", *map(str, paths), "-o", str(tmp_path / "site"),
         "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline, workers = time.monotonic() + 60, []
    while time.monotonic() < deadline and not workers:
        time.sleep(0.05)
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        workers = [
            pid for pid in children
            if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()
        ]  # fmt: skip
    assert workers, "no worker was started"
    time.sleep(1.0)  # inside its first page
    os.kill(int(workers[0]), signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == ResultError.exit_code, err
    assert "Traceback" not in err
    assert "worker process died" in err.strip().splitlines()[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == []
