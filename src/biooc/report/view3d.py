"""The interactive 3D view of a motion: a plotly.js figure (data, layout and animation
frames) written as JSON into the page and drawn by the site's ``report.js`` with the one
``plotly.min.js`` the site ships (offline, from a file:// URL).

Bodies are drawn as their surfaces (cylinders, cuboids, cones, pyramids), muscles as lines
from origin to insertion coloured by activation (blue 0 to red 1), the end effector path, the
targets and the constraint circle (the steering wheel). Play/pause buttons and a time slider
drive the frames.
"""

from __future__ import annotations

import html
import json

import numpy as np

from biooc.report.data import (
    ResultData,
    circle_points,
    end_effector,
    log_spiral_curve,
    muscle_endpoints,
    targets,
)
from biooc.report.geometry import body_mesh

MAX_FRAMES = 120
BODY_COLOURS = ("#c9a27e", "#b0c4de", "#d8bfd8", "#c5e0b4", "#f4d03f", "#aed6f1")
ACTIVATION_SCALE = [[0.0, "rgb(40,90,220)"], [1.0, "rgb(220,30,30)"]]


def activation_colour(a: float) -> str:
    """The line colour of activation ``a`` (0 blue, 1 red), as on the view's colour bar."""
    a = float(np.clip(a, 0.0, 1.0))
    lo, hi = np.array([40, 90, 220]), np.array([220, 30, 30])
    r, g, b = (lo + a * (hi - lo)).round().astype(int)
    return f"rgb({r},{g},{b})"


def frame_nodes(n_nodes: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Node indices of the animation frames: every node, or an even subsample of a long
    simulation (first and last kept)."""
    if n_nodes <= max_frames:
        return np.arange(n_nodes)
    return np.unique(np.linspace(0, n_nodes - 1, max_frames).round().astype(int))


def _r(a: np.ndarray) -> list:
    """Coordinates rounded to 10 micrometres: plenty for a view, a tenth of the JSON."""
    return np.round(np.asarray(a, float), 5).tolist()


def _xyz(points: np.ndarray) -> dict:
    return {"x": _r(points[:, 0]), "y": _r(points[:, 1]), "z": _r(points[:, 2])}


def _name(text: str) -> str:
    # plotly renders a subset of HTML in names and hover text; show user strings literally
    return html.escape(str(text))


def _activation_at(act: np.ndarray, node: int) -> float:
    """Activation at a node: the interval that starts there (the last interval at the end)."""
    return float(act[min(node, len(act) - 1)]) if len(act) else 0.0


def figure(data: ResultData) -> dict:
    """The plotly figure ``{"data", "layout", "frames"}`` of a result's motion."""
    nodes = frame_nodes(data.n_nodes)
    traces, dynamic = [], []
    updates: list[list[dict]] = [[] for _ in nodes]

    for b, body in enumerate(data.bodies):
        verts, faces = body_mesh(data, body)
        dynamic.append(len(traces))
        traces.append(
            {
                "type": "mesh3d",
                "name": _name(body),
                **_xyz(verts[0]),
                "i": faces[:, 0].tolist(),
                "j": faces[:, 1].tolist(),
                "k": faces[:, 2].tolist(),
                "color": BODY_COLOURS[b % len(BODY_COLOURS)],
                "opacity": 0.55,
                "flatshading": True,
                "showlegend": True,
                "hoverinfo": "name",
            }
        )
        for u, n in enumerate(nodes):
            updates[u].append(_xyz(verts[n]))

    for name, (xo, xi) in muscle_endpoints(data).items():
        act = data.muscles[name].activation
        dynamic.append(len(traces))
        traces.append(
            {
                "type": "scatter3d",
                "mode": "lines",
                "name": _name(name),
                **_xyz(np.stack([xo[0], xi[0]])),
                "hoverinfo": "name",
                "line": {"width": 6, "color": activation_colour(_activation_at(act, 0))},
            }
        )
        for u, n in enumerate(nodes):
            updates[u].append(
                {
                    **_xyz(np.stack([xo[n], xi[n]])),
                    "line": {"width": 6, "color": activation_colour(_activation_at(act, n))},
                }
            )

    label, path = end_effector(data)
    traces.append(
        {
            "type": "scatter3d",
            "mode": "lines",
            "name": _name(f"path of the {label}"),
            **_xyz(path),
            "line": {"width": 3, "color": "#555"},
        }
    )
    dynamic.append(len(traces))
    traces.append(
        {
            "type": "scatter3d",
            "mode": "markers",
            "name": _name(label),
            **_xyz(path[:1]),
            "marker": {"size": 4, "color": "#000"},
        }
    )
    for u, n in enumerate(nodes):
        updates[u].append(_xyz(path[n : n + 1]))

    circle = circle_points(data)
    if circle is not None:
        traces.append(
            {
                "type": "scatter3d",
                "mode": "lines",
                "name": "circle constraint",
                **_xyz(circle),
                "line": {"width": 4, "color": "#2e8b57"},
            }
        )
    spiral = data.problem.get("log_spiral")
    if spiral:
        curve = log_spiral_curve(path, spiral["center"], spiral["normal"])
        traces.append(
            {
                "type": "scatter3d",
                "mode": "lines",
                "name": "logarithmic spiral",
                **_xyz(curve),
                "line": {"width": 3, "color": "#ff7f0e", "dash": "dash"},
            }
        )
    marks = targets(data)
    if marks:
        pts = np.stack([x for _, x in marks])
        traces.append(
            {
                "type": "scatter3d",
                "mode": "markers",
                "name": "targets",
                **_xyz(pts),
                "text": [_name(t) for t, _ in marks],
                "hoverinfo": "text",
                "marker": {"size": 6, "symbol": "x", "color": "#d62728"},
            }
        )
    if data.muscles:
        traces.append(
            {
                "type": "scatter3d",
                "mode": "markers",
                "name": "activation",
                "showlegend": False,
                **_xyz(path[:1]),
                "hoverinfo": "skip",
                "marker": {
                    "size": 0.1,
                    "color": [0.0],
                    "cmin": 0,
                    "cmax": 1,
                    "opacity": 0,
                    "colorscale": ACTIVATION_SCALE,
                    "showscale": True,
                    "colorbar": {"title": {"text": "activation"}, "len": 0.5},
                },
            }
        )

    times = data.time[nodes]
    frame_ms = max(30, int(1000 * float(np.median(np.diff(times)))) if len(times) > 1 else 100)
    frames = [{"name": str(u), "data": updates[u], "traces": dynamic} for u in range(len(nodes))]
    steps = [
        {
            "method": "animate",
            "label": f"{t:.3f}",
            "args": [
                [str(u)],
                {
                    "mode": "immediate",
                    "frame": {"duration": 0, "redraw": True},
                    "transition": {"duration": 0},
                },
            ],
        }
        for u, t in enumerate(times)
    ]
    play = {
        "frame": {"duration": frame_ms, "redraw": True},
        "fromcurrent": True,
        "transition": {"duration": 0},
    }
    pause = {
        "mode": "immediate",
        "frame": {"duration": 0, "redraw": False},
        "transition": {"duration": 0},
    }
    layout = {
        "scene": {
            "aspectmode": "data",
            "xaxis": {"title": {"text": "x (m)"}},
            "yaxis": {"title": {"text": "y (m)"}},
            "zaxis": {"title": {"text": "z (m)"}},
        },
        "margin": {"l": 0, "r": 0, "t": 30, "b": 0},
        "height": 620,
        "legend": {"x": 0, "y": 1},
        "updatemenus": [
            {
                "type": "buttons",
                "showactive": False,
                "x": 0.0,
                "y": 0.0,
                "xanchor": "left",
                "yanchor": "top",
                "direction": "left",
                "buttons": [
                    {"label": "Play", "method": "animate", "args": [None, play]},
                    {"label": "Pause", "method": "animate", "args": [[None], pause]},
                ],
            }
        ],
        "sliders": [
            {
                "active": 0,
                "steps": steps,
                "x": 0.15,
                "len": 0.85,
                "y": 0.0,
                "currentvalue": {"prefix": "t = ", "suffix": " s"},
            }
        ],
    }
    return {"data": traces, "layout": layout, "frames": frames}


def figure_json(data: ResultData) -> str:
    """The figure as JSON that is safe inside ``<script type="application/json">``."""
    text = json.dumps(figure(data), separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
