"""``biooc cache info``: the cache of compiled node functions."""

from __future__ import annotations

import sys

from rich.console import Console
from rich.table import Table


def show_cache() -> None:
    """``biooc cache info``: the cache directory, its entries and the compiler."""
    from biooc.transcription.cache_compile import compile_mode, compiler
    from biooc.transcription.cache_store import cache_dir, enabled, entries

    root = cache_dir()
    items = entries(root)
    total = sum(e.size_bytes for e in items)
    cc = compiler() or "none (node functions run uncompiled)"
    state = "on" if enabled() else "off (BIOOC_CACHE)"
    out = Console(width=None if sys.stdout.isatty() else 160)
    out.print(
        f"cache {root}: {state}; {len(items)} entries, {total / 1e6:.1f} MB; "
        f"{sum(e.compiled for e in items)} compiled; compiler {cc}; compile {compile_mode()}",
        soft_wrap=True,
    )
    if items:
        table = Table("node function", "compiled", "size_MB", "created", "key")
        for e in items:
            table.add_row(e.name, "yes" if e.compiled else "no", f"{e.size_bytes / 1e6:.2f}",
                          e.created, e.key[:16])  # fmt: skip
        out.print(table)
