"""``biooc muscles``: the moment arms of a model's muscles over the elbow's range."""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from biooc.results.atomic import check_output_file


def run_muscles(scenario: Path, *, output: Path | None = None, variant: str | None = None) -> Path:
    """``biooc muscles``: moment arm table, Murray (1995) check, jump flags and a plot."""
    from biooc.errors import ScenarioError
    from biooc.muscles.moment_arms import murray_check, plot_sweep, sweep_moment_arms
    from biooc.scenario.build import build_chain, build_muscles
    from biooc.scenario.load import load_scenario

    loaded = load_scenario(scenario, variant=variant)
    muscles = build_muscles(loaded.spec.model)
    if not muscles:
        msg = "the model has no muscles"
        raise ScenarioError(msg, path=f"{scenario}: model.muscles")
    chain = build_chain(loaded.spec.model)
    elbow = chain.joint_by_name.get("elbow")
    if elbow is None or elbow.kind != "cardan":
        # the sweep is the thesis' elbow (flexion, pronation); an imported OpenSim model's
        # moment arms are checked against OpenSim's own (python -m biooc.bench.osim)
        known = ", ".join(f"{j.name} ({j.kind})" for j in chain.joints)
        msg = (
            "biooc muscles sweeps the thesis' elbow, a cardan joint named 'elbow'; this model "
            f"has none (joints: {known})"
        )
        raise ScenarioError(msg, path=f"{scenario}: model.joints")
    sweep = sweep_moment_arms(chain, muscles)
    table = Table(title=f"{loaded.spec.name}: moment arms at 90 deg flexion, neutral pronation")
    for col in ("muscle", "axis", "model (cm)", "Murray 1995 (cm)", "check"):
        table.add_column(col)
    for name, axis, value, ref, ok in murray_check(sweep):
        table.add_row(
            name,
            axis,
            f"{100 * value:+.2f}",
            "-" if ref is None else f"{100 * ref:+.1f}",
            "ok" if ok else "OFF",
        )
    out = Console(width=None if sys.stdout.isatty() else 160)
    out.print(table)
    lengths = Table(title="lengths over the range (m)")
    for col in ("muscle", "min", "max"):
        lengths.add_column(col)
    for k, name in enumerate(sweep.names):
        lengths.add_row(name, f"{sweep.length[k].min():.3f}", f"{sweep.length[k].max():.3f}")
    out.print(lengths)
    jumps = sweep.jumps()
    out.print(
        "no jumps in length or moment arm over the range"
        if not jumps
        else "jumps (a path flipping sides):\n  " + "\n  ".join(jumps)
    )
    path = Path(output) if output else Path("results") / f"{loaded.spec.name}-muscles.png"
    check_output_file(path)
    plot_sweep(sweep, path)
    out.print(f"wrote {path}")
    return path
