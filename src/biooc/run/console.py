"""The console shared by the commands, Ipopt's progress line and the names of output files."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.progress import Progress, TextColumn

#: stderr: the results' summaries and progress, never mixed with a command's data output
console = Console(stderr=True)


def ipopt_progress(label: str, quiet: bool):
    """A rich status line showing Ipopt's iterations; returns (context, report callback)."""
    from rich.progress import SpinnerColumn, TimeElapsedColumn

    progress = Progress(
        SpinnerColumn(),
        TextColumn(f"[bold]{label}[/]"),
        TextColumn("{task.description}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=quiet or not console.is_terminal,
    )
    task = progress.add_task("starting Ipopt", total=None)

    def report(iteration: int, objective: float, infeasibility: float) -> None:
        progress.update(
            task,
            description=(
                f"iter {iteration:4d}  objective {objective: .6e}  "
                f"infeasibility {infeasibility:.2e}"
            ),
        )

    return progress, report


def derived_output(base: Path, *parts: str | None) -> Path:
    """``base`` with ``-part`` suffixes (variant, criterion) added to its stem, in the same
    directory. Each part is reduced to letters, digits, ``_``, ``-`` and ``.``, so that a name
    from the command line or a scenario cannot climb out of the directory (``../x``)."""
    import re

    def clean_part(part: str) -> str:
        part = re.sub(r"[^A-Za-z0-9_.-]|\.\.+", "_", part)
        return re.sub(r"_+", "_", part).strip("._") or "_"

    clean = [clean_part(p) for p in parts if p]
    if not clean:
        return base
    return base.with_name(f"{base.stem}-{'-'.join(clean)}{base.suffix}")


def partial_output(out: Path) -> Path:
    """The partial result of an interrupted solve: ``NAME.partial.h5`` next to ``out``."""
    return out.with_name(f"{out.stem}.partial{out.suffix or '.h5'}")
