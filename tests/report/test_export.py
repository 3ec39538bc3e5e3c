"""``biooc export``: CSV and OpenSim Storage files read back equal the HDF5 result."""

from __future__ import annotations

import csv

import h5py
import numpy as np
import pytest

from biooc.errors import ResultError
from biooc.report.export import export_result, read_sto
from tests.report.conftest import biooc_cli


def _expected(path) -> dict[str, np.ndarray]:
    """Columns computed straight from the HDF5 file (zero-order hold of interval values)."""
    out = {}
    with h5py.File(path, "r") as f:
        n = len(f["time"])
        out["time"] = f["time"][()]
        for name, g in f["joints"].items():
            for k in range(g["angle"].shape[1]):
                out[f"{name}_{k + 1}"] = g["angle"][:, k]
        for name, g in f["joints"].items():
            if "torque" in g:
                tau = g["torque"][()]
                for k in range(tau.shape[1]):
                    col = np.r_[tau[:, k], tau[-1, k]]
                    out[f"{name}_{k + 1}_moment"] = col
        for name, g in f.get("muscles", {}).items():
            for key in ("activation", "force"):
                v = g[key][()]
                out[f"{name}_{key}"] = np.r_[v, v[-1]]
        assert all(len(v) == n for v in out.values())
    return out


@pytest.mark.parametrize("stem", ["shotput", "steering"])
def test_sto_round_trip(tmp_path, shipped_results, stem):
    path = shipped_results[stem]
    out = tmp_path / f"{stem}.sto"
    proc = biooc_cli("export", path, "--format", "sto", "-o", out)
    assert proc.returncode == 0, proc.stderr
    lines = out.read_text().splitlines()
    end = lines.index("endheader")
    header_lines = lines[:end]
    assert "version=1" in header_lines
    assert "inDegrees=no" in header_lines
    header, labels, values = read_sto(out)
    assert labels[0] == "time"
    assert lines[end + 1].split("\t") == labels
    assert int(header["nRows"]) == values.shape[0]
    assert int(header["nColumns"]) == len(labels) == values.shape[1]
    expected = _expected(path)
    assert sorted(labels) == sorted(expected)
    for i, label in enumerate(labels):
        np.testing.assert_array_equal(values[:, i], expected[label], err_msg=label)
    if stem == "shotput":
        assert "BIC_activation" in labels
        assert "TRI_force" in labels


def test_csv_round_trip(tmp_path, shipped_results):
    path = shipped_results["arm_lift"]
    proc = biooc_cli("export", path, "--format", "csv", "-o", tmp_path / "a.csv")
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "a.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "time (s)"
    assert all(h.endswith(")") for h in header)  # every column names its unit
    values = np.array(rows[1:], float)
    expected = _expected(path)
    names = ["time" if h == "time (s)" else h.rsplit(" (", 1)[0] for h in header]
    assert sorted(names) == sorted(expected)
    for i, name in enumerate(names):
        np.testing.assert_array_equal(values[:, i], expected[name], err_msg=name)


def test_export_default_path_and_errors(tmp_path, shipped_results):
    src = tmp_path / "r.h5"
    src.write_bytes(shipped_results["reach"].read_bytes())
    assert export_result(src, "sto") == tmp_path / "r.sto"
    assert (tmp_path / "r.sto").is_file()
    proc = biooc_cli("export", tmp_path / "missing.h5", "--format", "csv")
    assert proc.returncode == ResultError.exit_code
    assert proc.stderr.startswith("error: ") and "missing.h5" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = biooc_cli("export", src, "--format", "csv", "-o", tmp_path / "nodir" / "x.csv")
    assert proc.returncode == ResultError.exit_code
    assert "does not exist" in proc.stderr
    assert sorted(p.name for p in tmp_path.glob(".*.tmp")) == []
    proc = biooc_cli("export", src, "--format", "xlsx")
    assert proc.returncode == 2
    bad = tmp_path / "bad.sto"
    bad.write_text("x\nversion=1\n")
    with pytest.raises(ResultError, match="endheader"):
        read_sto(bad)


def test_activation_dynamics_exports_excitations_and_activation_states(
    tmp_path, activation_dynamics_result
):
    path = activation_dynamics_result
    out = export_result(path, "csv", tmp_path / "ad.csv")
    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    units = dict(h[:-1].rsplit(" (", 1) for h in rows[0])
    values = np.array(rows[1:], float)
    column = {name: values[:, i] for i, name in enumerate(units)}
    with h5py.File(path, "r") as f:
        assert len(f["muscles"]) > 0
        for name, g in f["muscles"].items():
            e, nodes = g["excitation"][()], g["activation_node"][()]
            assert units[f"{name}_excitation"] == units[f"{name}_activation_state"] == "1"
            np.testing.assert_array_equal(column[f"{name}_excitation"], np.r_[e, e[-1]])
            np.testing.assert_array_equal(column[f"{name}_activation_state"], nodes)
        n_muscles = len(f["muscles"])
    header, labels, _ = read_sto(export_result(path, "sto", tmp_path / "ad.sto"))
    assert "excitations" in header["units"]
    assert sum(lab.endswith("_excitation") for lab in labels) == n_muscles
    assert sum(lab.endswith("_activation_state") for lab in labels) == n_muscles
