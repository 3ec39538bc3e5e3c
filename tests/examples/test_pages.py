"""The report and export of the muscle examples E1 and E2 (``kind = "muscle_example"``): the
console summary, the result pages and their numbers, the thesis-style figures (Eerr clipped to
[-1.5, 2] %), the comparison of integrators, CSV/.sto export and incomplete files."""

from __future__ import annotations

import csv
import shutil

import h5py
import numpy as np
import pytest

from biooc.errors import ResultError
from biooc.examples.data import ExampleData
from biooc.examples.figures import (
    EERR_YLIM,
    fig_energy_error,
    outside,
    overlay_energy_error,
)
from biooc.report.data import load_result
from biooc.report.export import export_result, read_sto
from biooc.report.site import groups
from tests.report.conftest import biooc_cli

FIGURES = ("motion", "muscle", "energy", "energy_error")


def _stored(path) -> dict:
    """The numbers a page must show, straight from the HDF5 file."""
    with h5py.File(path, "r") as f:
        d = f["diagnostics"]
        eerr = d["energy_error_percent"][()]
        out = {
            "integrator": f.attrs["integrator"],
            "steps": len(f["time"]) - 1,
            "dt": f["time"][1] - f["time"][0],
            "echec": np.max(np.abs(d["energy_error"][()])),
            "eerr": np.median(np.abs(eerr[np.isfinite(eerr)])),
        }
        if "angular_momentum_error" in d:
            out["lchec"] = np.max(np.linalg.norm(d["angular_momentum_error"][()], axis=1))
    return out


def test_example_pages_show_the_stored_errors(example_site, example_results):
    site = example_site
    d = site.directory
    for stem, path in example_results.items():
        text = (d / f"{stem}.html").read_text()
        s = _stored(path)
        for label in (
            "integrator",
            "steps N",
            "time step dt (s)",
            "max |Echec| (J)",
            "median |Eerr| (%)",
            "wall time (s)",
            "Scenario",
            "No 3D view",
        ):
            assert label in text, f"{stem}: no {label!r}"
        assert f"<td>{s['integrator']}</td>" in text
        assert f"<td>{s['steps']}</td>" in text
        assert f"<td>{s['dt']:.4g}</td>" in text
        assert f"<td>{s['echec']:.2e}</td>" in text
        assert f"<td>{s['eerr']:.2e}</td>" in text
        assert "Maas (2014) example" in text  # the description
        assert "plotly.min.js" not in text  # no 3D view, no plotly
        assert ("max |Lchec|" in text) == ("lchec" in s)
        if "lchec" in s:
            assert f"<td>{s['lchec']:.2e}</td>" in text
        stems = [*FIGURES, "angular_momentum"] if "lchec" in s else FIGURES
        for fig in stems:
            assert f"{stem}/{fig}.png" in text
            assert (d / stem / f"{fig}.svg").read_text().lstrip().startswith("<?xml")
        assert (d / stem / "angular_momentum.png").exists() == ("lchec" in s)
    assert 'href="compare-e1a.html"' in (d / "e1a.html").read_text()
    assert "compare-e2a" not in (d / "e2a.html").read_text()  # a single result
    index = (d / "index.html").read_text()
    assert f"<td>{_stored(example_results['e1a-rk4'])['echec']:.2e}</td>" in index


def test_comparison_of_integrators(example_site, example_results):
    site = example_site
    text = (site.directory / "compare-e1a.html").read_text()
    assert "e1a: integrators compared" in text
    for stem in ("e1a", "e1a-rk4"):
        s = _stored(example_results[stem])
        assert f'href="{stem}.html"' in text
        assert f"<td>{s['integrator']}</td>" in text
        assert f"<td>{s['echec']:.2e}</td>" in text
    for stem in ("energy_error", "muscle"):
        assert (site.directory / "compare-e1a" / f"{stem}.png").is_file()
    assert not (site.directory / "compare-e1a" / "angular_momentum.png").exists()  # E1
    # the variational integrator conserves energy to round-off, RK4 does not
    var, rk4 = (_stored(example_results[s])["echec"] for s in ("e1a", "e1a-rk4"))
    assert var < 1e-12 < rk4


def test_energy_error_figures_show_the_data_with_the_thesis_axis(example_results):
    rk4 = load_result(example_results["e1a-rk4"])
    var = load_result(example_results["e1a"])
    assert isinstance(rk4, ExampleData) and rk4.integrator == "rk4"
    with h5py.File(example_results["e1a-rk4"], "r") as f:
        echec = f["diagnostics/energy_error"][()]
        eerr = f["diagnostics/energy_error_percent"][()]
        E, W = f["diagnostics/energy_total"][()], f["diagnostics/muscle_work"][()]
    # Echec (6.14) is the per-step balance E_n+1 - E_n - W_n: it sums to the total imbalance
    np.testing.assert_allclose(rk4.work_cumulative[-1], W.sum(), rtol=1e-12)
    np.testing.assert_allclose(E[-1] - E[0] - W.sum(), echec.sum(), rtol=1e-9, atol=1e-18)
    fig = fig_energy_error(rk4)
    ax_echec, ax_eerr = fig.axes
    np.testing.assert_array_equal(ax_echec.lines[0].get_ydata(), echec)
    np.testing.assert_array_equal(ax_eerr.lines[0].get_ydata(), eerr)
    assert ax_eerr.get_ylim() == EERR_YLIM == (-1.5, 2.0)
    overlay = overlay_energy_error([var, rk4])
    assert overlay.axes[2].get_ylim() == EERR_YLIM
    assert [line.get_label() for line in overlay.axes[0].lines] == ["variational", "rk4"]
    assert outside(np.array([np.nan, -2.0, 0.0, 1.9, 2.5])) == 2


def test_console_summary_lists_examples(tmp_path, example_results):
    paths = [example_results[s] for s in ("e1a-rk4", "e2a")]
    proc = biooc_cli("report", *paths, "-o", tmp_path / "site")
    assert proc.returncode == 0, proc.stderr
    for path in paths:
        row = next(line for line in proc.stdout.splitlines() if f" {path.name} " in line)
        s = _stored(path)
        assert "muscle_example" in row and f" {s['integrator']} " in row
        assert f" {s['echec']:.2e} " in row, row
    assert (tmp_path / "site" / "e2a.html").is_file()


def test_same_name_groups_never_mix_examples_and_mechanics(
    tmp_path, example_results, shipped_results
):
    fake = tmp_path / "pendulum-named-e1a.h5"
    shutil.copyfile(shipped_results["pendulum3"], fake)
    with h5py.File(fake, "r+") as f:
        f.attrs["scenario_name"] = "e1a"
    datas = [load_result(p) for p in (example_results["e1a"], fake, example_results["e1a-rk4"])]
    assert groups(datas) == {("e1a", True): [0, 2]}


def test_incomplete_example_is_one_line_error(tmp_path, example_results):
    bad = tmp_path / "bad.h5"
    shutil.copyfile(example_results["e2a"], bad)
    with h5py.File(bad, "r+") as f:
        del f["muscle/cc_length"]
    proc = biooc_cli("report", bad, "-o", tmp_path / "site")
    assert proc.returncode == ResultError.exit_code
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "bad.h5" in lines[0] and "muscle/cc_length" in lines[0]
    assert not (tmp_path / "site").exists()
    with pytest.raises(ResultError, match="muscle/cc_length"):
        export_result(bad, "csv")
    assert not bad.with_suffix(".csv").exists()


def _columns(path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        out = {"time": f["time"][()]}
        if f.attrs["example"] == "point_mass":
            out["q"] = f["coordinates"][:, 0]
        for key in ("length", "cc_length", "force", "activation"):
            out[f"muscle_{key}"] = f[f"muscle/{key}"][()]
    return out


def test_export_examples(tmp_path, example_results):
    out = tmp_path / "e1a-rk4.sto"
    proc = biooc_cli("export", example_results["e1a-rk4"], "--format", "sto", "-o", out)
    assert proc.returncode == 0, proc.stderr
    header, labels, values = read_sto(out)
    assert header["inDegrees"] == "no" and "m, N" in header["units"]
    expected = _columns(example_results["e1a-rk4"])
    assert labels == [
        "time",
        "q",
        "muscle_length",
        "muscle_cc_length",
        "muscle_force",
        "muscle_activation",
    ]
    for i, label in enumerate(labels):
        np.testing.assert_array_equal(values[:, i], expected[label], err_msg=label)
    src = tmp_path / "e2a.h5"
    shutil.copyfile(example_results["e2a"], src)
    assert export_result(src, "csv") == tmp_path / "e2a.csv"
    with (tmp_path / "e2a.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [
        "time (s)",
        "muscle_length (m)",
        "muscle_cc_length (m)",
        "muscle_force (N)",
        "muscle_activation (1)",
    ]
    expected = _columns(src)
    got = np.array(rows[1:], float)
    for i, name in enumerate(
        ["time", "muscle_length", "muscle_cc_length", "muscle_force", "muscle_activation"]
    ):
        np.testing.assert_array_equal(got[:, i], expected[name], err_msg=name)
