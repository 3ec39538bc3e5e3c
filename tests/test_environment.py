"""The pinned environment: constraints.txt pins every runtime and dev dependency exactly, the
installed versions are the pinned ones (make installs with -c constraints.txt), and a result
records the versions that ran."""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import re
from importlib import metadata
from pathlib import Path

import pytest

from biooc._threads import keep_freed_memory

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


class _Mallinfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                     "uordblks", "fordblks", "keepcost")
    ]  # fmt: skip


def test_a_large_block_comes_from_the_heap_and_stays_there_when_freed():
    """What MUMPS does at every factorisation: allocate its factor storage (here 64 MB) and
    free it. With biooc's heap settings (imported by every command, worker and this suite's
    conftest) the block is not a fresh mmap and its memory is kept for the next one."""
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    if not keep_freed_memory() or not hasattr(libc, "mallinfo2"):
        pytest.skip("not glibc >= 2.33: biooc leaves the allocator as it is")
    libc.mallinfo2.restype = _Mallinfo2
    libc.malloc.restype = ctypes.c_void_p
    libc.free.argtypes = (ctypes.c_void_p,)
    size = 64 * 1024 * 1024
    mapped = libc.mallinfo2().hblkhd
    block = libc.malloc(size)
    assert block
    assert libc.mallinfo2().hblkhd < mapped + size, "the block was mapped, not from the heap"
    libc.free(block)
    assert libc.mallinfo2().fordblks >= size, "the freed block was returned to the kernel"
