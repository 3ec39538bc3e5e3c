"""HTML of the muscle examples' pages (E1, E2) on the report site: one page per result
(summary, figures, the scenario text) and one comparison page per example, its integrators
side by side. The helpers (escaping, tables, the page shell) are those of
:mod:`biooc.report.pages`.
"""

from __future__ import annotations

from collections.abc import Sequence

from biooc.examples.data import ExampleData
from biooc.report.pages import _definitions, _figures, _heading, e, number, shell, table

NO_VIEW = (
    '<p class="no-view3d">No 3D view: a muscle example is one point mass (E1) or one arm (E2) '
    "on a straight muscle; the figures show its motion.</p>"
)


def example_summary_items(data: ExampleData) -> list[tuple[str, str]]:
    """Summary of a muscle example result, as (label, HTML)."""
    items = [
        ("scenario", e(data.name)),
        ("file", e(data.path.name)),
        ("kind", e(f"{data.kind} ({data.title})")),
        ("integrator", e(data.integrator)),
        ("created", e(data.created)),
        ("steps N", e(data.n_steps)),
        ("time step dt (s)", number(data.dt, ".4g")),
        ("duration (s)", number(data.time[-1] - data.time[0])),
        ("max |Echec| (J), (6.14)", number(data.max_abs_echec, ".2e")),
        ("median |Eerr| (%), (6.16)", number(data.median_abs_eerr, ".2e")),
    ]
    if data.max_abs_echec_state is not None:
        items.append(
            ("max |Echec| against W as a state (J)", number(data.max_abs_echec_state, ".2e"))
        )
    if data.max_abs_lchec is not None:
        items.append(("max |Lchec| (N m s), (6.18)", number(data.max_abs_lchec, ".2e")))
    items += [
        ("muscle work W(T) (J)", number(data.work_cumulative[-1], ".4g")),
        ("wall time (s)", number(data.wall_time_s, ".3g")),
    ]
    return items


def example_page(
    data: ExampleData,
    *,
    directory: str,
    figures: Sequence[tuple[str, str]],
    compare_link: str | None,
) -> str:
    """The page of one muscle example result: summary, figures, the scenario text."""
    parts = _heading(data, compare_link, "integrators")
    parts.append("<h2>Summary</h2>" + _definitions(example_summary_items(data)))
    parts.append("<h2>Motion</h2>" + NO_VIEW)
    parts.append("<h2>Figures</h2>" + _figures(figures, directory))
    parts.append(
        "<h2>Scenario</h2><details open><summary>as loaded</summary>"
        f'<pre class="scenario">{e(data.scenario_text)}</pre></details>'
    )
    return shell(f"{data.name}: {data.path.name}", "\n".join(parts))


def example_compare_page(
    name: str,
    entries: Sequence[tuple[ExampleData, str]],
    *,
    directory: str,
    figures: Sequence[tuple[str, str]],
    description: str,
) -> str:
    """The comparison page of one muscle example: its integrators side by side."""
    parts = [f"<h1>{e(name)}: integrators compared</h1>"]
    if description:
        parts.append(f'<p class="description">{e(description)}</p>')
    rows = [
        [
            f'<a href="{e(href)}">{e(data.path.name)}</a>',
            e(data.integrator),
            e(data.n_steps),
            number(data.dt, ".4g"),
            number(data.wall_time_s, ".3g"),
            number(data.max_abs_echec, ".2e"),
            number(data.median_abs_eerr, ".2e"),
            number(data.max_abs_lchec, ".2e"),
        ]
        for data, href in entries
    ]
    header = ["result", "integrator", "steps", "dt (s)", "wall time (s)", "max |Echec| (J)",
              "median |Eerr| (%)", "max |Lchec| (N m s)"]  # fmt: skip
    parts.append(table(header, rows, "compare"))
    parts.append("<h2>Overlays</h2>" + _figures(figures, directory))
    return shell(f"{name}: integrators compared", "\n".join(parts))
