"""HTML of the report site: the index, one page per result and one comparison page per
scenario. Every string that comes from a result or a scenario (names, descriptions, the
scenario text, solver messages) goes through :func:`e` (``html.escape``); the 3D figure is
JSON inside ``<script type="application/json">`` with ``<``, ``>`` and ``&`` escaped.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence

import numpy as np

from biooc.examples.data import ExampleData
from biooc.report.data import ResultData


def e(value) -> str:
    """HTML-escaped text of any value (quotes included, safe in attributes)."""
    return html.escape(str(value), quote=True)


def number(value, fmt: str = ".4g") -> str:
    """A number for a table cell; blank for None, 'nan' kept visible."""
    if value is None or value == "":
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    try:
        x = float(value)
    except (TypeError, ValueError):
        return e(value)
    if math.isnan(x):
        return "nan"
    if fmt == "d":
        return e(f"{round(x):d}")
    return e(format(x, fmt))


def shell(title: str, body: str, *, scripts: Sequence[str] = ()) -> str:
    """A complete page: ``title`` is plain text (escaped here), ``body`` is HTML."""
    tags = "".join(f'<script src="{e(s)}"></script>' for s in scripts)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f'<title>{e(title)}</title>\n<link rel="icon" href="data:,">\n'
        f'<link rel="stylesheet" href="style.css">\n{tags}\n</head>\n<body>\n'
        '<nav><a href="index.html">biooc report</a></nav>\n<main>\n'
        f"{body}\n</main>\n</body>\n</html>\n"
    )


def table(header: Iterable[str], rows: Iterable[Iterable[str]], cls: str = "") -> str:
    """A table; header cells are escaped, row cells are HTML already."""
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{e(cls)}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _definitions(items: Iterable[tuple[str, str]]) -> str:
    """A two-column key/value table; keys escaped, values HTML."""
    rows = "".join(f"<tr><th>{e(k)}</th><td>{v}</td></tr>" for k, v in items)
    return f'<table class="summary">{rows}</table>'


def summary_items(data: ResultData) -> list[tuple[str, str]]:
    """Solver and physics summary of a result (item 4 of the issue), as (label, HTML)."""
    d, s = data.diagnostics, data.solver
    E = data.energy["total"]
    items = [
        ("scenario", e(data.name)),
        ("file", e(data.path.name)),
        ("kind", e(data.kind)),
        ("integrator", e(data.integrator)),
        ("created", e(data.created)),
        ("steps N", e(data.n_nodes - 1)),
        ("duration (s)", number(data.time[-1] - data.time[0])),
    ]
    if s is not None:
        items += [
            (
                "solver status",
                f'<span class="status {"ok" if s.success else "fail"}">{e(s.status)}</span>',
            ),
            ("criterion", e(s.criterion)),
            ("objective", number(s.objective, ".6g")),
            ("iterations", number(s.iterations, "d")),
            ("solver wall time (s)", number(s.wall_time_s, ".3g")),
            ("NLP constraint violation", number(s.constraint_violation, ".2e")),
        ]
        items += [(f"term {k}", number(v, ".6g")) for k, v in s.terms.items()]
    items += [
        ("max constraint residual |g| (m or 1)", number(d.max_constraint_residual, ".2e")),
        ("max momentum residual (kg m^2/s)", number(d.max_momentum_residual, ".2e")),
        ("energy drift E(T) - E(0) (J)", number(E[-1] - E[0], "+.3e")),
        ("wall time (s)", number(d.wall_time_s, ".3g")),
    ]
    if d.final_point_error is not None:
        items += [
            ("final point error (m)", number(d.final_point_error, ".2e")),
            ("final momentum (N s)", number(d.final_momentum, ".2e")),
        ]
    return items


def _figures(figures: Sequence[tuple[str, str]], directory: str) -> str:
    """Figure blocks: (stem, caption) with the PNG shown and the SVG linked."""
    out = []
    for stem, caption in figures:
        png, svg = f"{directory}/{stem}.png", f"{directory}/{stem}.svg"
        out.append(
            f'<figure class="plot" data-figure="{e(stem)}"><a href="{e(svg)}">'
            f'<img src="{e(png)}" alt="{e(caption)}" loading="eager"></a>'
            f'<figcaption>{e(caption)} <a href="{e(svg)}">SVG</a> '
            f'<a href="{e(png)}">PNG</a></figcaption></figure>'
        )
    return "\n".join(out)


def result_page(
    data: ResultData,
    *,
    directory: str,
    figures: Sequence[tuple[str, str]],
    view_json: str,
    compare_link: str | None,
) -> str:
    """The page of one result: summary, figures, 3D view and the scenario text."""
    parts = _heading(data, compare_link, "criteria")
    parts.append("<h2>Summary</h2>" + _definitions(summary_items(data)))
    if data.starts:
        parts.append(_starts_table(data))
    parts.append(
        '<h2>Motion</h2><div class="view3d" id="view3d"></div>'
        f'<script type="application/json" id="view3d-data">{view_json}</script>'
    )
    parts.append("<h2>Figures</h2>" + _figures(figures, directory))
    parts.append(
        "<h2>Scenario</h2><details open><summary>as loaded</summary>"
        f'<pre class="scenario">{e(data.scenario_text)}</pre></details>'
    )
    return shell(
        f"{data.name}: {data.path.name}", "\n".join(parts), scripts=("plotly.min.js", "report.js")
    )


def _starts_table(data: ResultData) -> str:
    """The starts of a multi-start result: the spread, and one row per start (the written
    one marked)."""
    best = data.solver.best_seed if data.solver else None
    rows = []
    for r in data.starts:
        mark = " (written)" if r.seed == best else ""
        rows.append(
            "<tr>"
            f"<td>{e(r.seed)}{e(mark)}</td><td>{e(r.status)}</td>"
            f"<td>{number(r.iterations, 'd')}</td><td>{number(r.objective, '.6g')}</td>"
            f"<td>{number(r.wall_time_s, '.3g')}</td>"
            "</tr>"
        )
    columns = ("seed", "status", "iterations", "objective", "wall time (s)")
    head = "<tr>" + "".join(f"<th>{c}</th>" for c in columns) + "</tr>"
    return (
        f"<h2>Starts</h2><p>{e(data.starts_summary)}</p>"
        f'<table class="starts">{head}{"".join(rows)}</table>'
    )


def index_page(
    entries: Sequence[tuple[ResultData | ExampleData, str]],
    comparisons: Sequence[tuple[str, str, int]],
) -> str:
    """The index: every result (data, page href) and every comparison (scenario, href, n)."""
    rows = []
    for data, href in entries:
        s = data.solver
        rows.append(
            [
                f'<a href="{e(href)}">{e(data.path.name)}</a>',
                e(data.name),
                e(data.kind),
                e(data.integrator),
                e(data.n_nodes - 1),
                e(s.status if s else ""),
                e(s.criterion if s else ""),
                number(s.objective if s else None, ".6g"),
                number(s.iterations if s else None, "d"),
                number(data.diagnostics.max_constraint_residual, ".2e"),
                number(data.diagnostics.max_momentum_residual, ".2e"),
                number(data.max_abs_echec, ".2e") if isinstance(data, ExampleData) else "",
            ]
        )
    body = [
        "<h1>biooc results</h1>",
        table(
            [
                "file",
                "scenario",
                "kind",
                "integrator",
                "steps",
                "solver status",
                "criterion",
                "objective",
                "iterations",
                "max |g|",
                "max momentum res. (kg m^2/s)",
                "max |Echec| (J)",
            ],
            rows,
            "index",
        ),
    ]
    if comparisons:
        items = "".join(
            f'<li><a href="{e(href)}">{e(name)}</a>: {n} results</li>'
            for name, href, n in comparisons
        )
        body.append(f'<h2>Comparisons</h2><ul class="comparisons">{items}</ul>')
    return shell("biooc results", "\n".join(body))


def compare_page(
    name: str,
    entries: Sequence[tuple[ResultData, str]],
    *,
    directory: str,
    figures: Sequence[tuple[str, str]],
    cross: tuple[list[str], list[list]] | None,
    description: str,
) -> str:
    """The comparison page of one scenario: the criteria side by side (thesis 8.2, 9.2)."""
    parts = [f"<h1>{e(name)}: criteria compared</h1>"]
    if description:
        parts.append(f'<p class="description">{e(description)}</p>')
    rows = []
    for data, href in entries:
        s = data.solver
        rows.append(
            [
                f'<a href="{e(href)}">{e(data.path.name)}</a>',
                e(s.criterion if s else data.kind),
                e(s.status if s else ""),
                number(s.iterations if s else None, "d"),
                number(s.wall_time_s if s else None, ".3g"),
                number(s.objective if s else None, ".6g"),
                number(data.time[-1] - data.time[0], ".4g"),
                number(data.diagnostics.max_momentum_residual, ".2e"),
            ]
        )
    parts.append(
        table(
            [
                "result",
                "criterion",
                "status",
                "iterations",
                "solver time (s)",
                "objective",
                "duration (s)",
                "max momentum res. (kg m^2/s)",
            ],
            rows,
            "compare",
        )
    )
    if cross is not None:
        header, values = cross
        parts.append(
            "<h2>Every criterion on every result</h2>"
            "<p>Rows: optimised for; columns: evaluated (from the compare CSV).</p>"
            + table(
                header,
                [[e(values_row[0])] + [number(v) for v in values_row[1:]] for values_row in values],
                "cross",
            )
        )
    parts.append("<h2>Overlays</h2>" + _figures(figures, directory))
    return shell(f"{name}: criteria compared", "\n".join(parts))


def _heading(data, compare_link: str | None, compared: str) -> list[str]:
    """Title, description and the link to the comparison page of a result page."""
    parts = [f"<h1>{e(data.name)} <small>{e(data.path.name)}</small></h1>"]
    if data.description:
        parts.append(f'<p class="description">{e(data.description)}</p>')
    if compare_link:
        parts.append(
            f'<p><a href="{e(compare_link)}">Compare the {compared} of {e(data.name)}</a></p>'
        )
    return parts
