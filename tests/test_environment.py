"""The pinned environment: constraints.txt pins every runtime and dev dependency exactly, the
installed versions are the pinned ones (make installs with -c constraints.txt), and a result
records the versions that ran."""

from __future__ import annotations

import json
import re
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep, f"constraints.txt: {line!r} is not an exact pin (name==version)"
        pins[_norm(name)] = version
    return pins


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirements(extra: str | None) -> list[str]:
    out = []
    for req in metadata.requires("biooc") or []:
        name = re.split(r"[ <>=!~;\[]", req, maxsplit=1)[0]
        marker = req.partition(";")[2]
        plain = extra is None and "extra ==" not in marker
        if plain or (extra and f'extra == "{extra}"' in marker):
            out.append(_norm(name))
    return out


@pytest.mark.parametrize("extra", [None, "dev"])
def test_every_dependency_is_pinned_and_installed_at_its_pin(extra):
    pins = _pins()
    for name in _requirements(extra):
        assert name in pins, f"{name} is not pinned in constraints.txt (make lock)"
        assert metadata.version(name) == pins[name], (
            f"{name} {metadata.version(name)} is installed, constraints.txt pins {pins[name]}"
        )


def test_a_result_records_the_versions_that_ran(tmp_path):
    import h5py

    from biooc.run.solve import run_solve

    out, _ = run_solve(ROOT / "scenarios" / "reach.yaml", output=tmp_path / "r.h5", nodes=6,
                       quiet=True)  # fmt: skip
    with h5py.File(out, "r") as f:
        versions = json.loads(f["solver"].attrs["package_versions"])
        assert f["solver"].attrs["python_version"]
    for name in _requirements(None):
        assert versions[name] == metadata.version(name)
