"""``biooc import MODEL.osim``: the explicit ``model`` section of an OpenSim model as YAML,
with the source line of every entry as a comment, for editing (:mod:`biooc.scenario.osim`)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import yaml

from biooc.errors import ScenarioError
from biooc.scenario.osim import ImportedModel, import_osim

_HEADER = """\
# The model section of {file} (OpenSim model {name!r}), written by `biooc import`.
# Paste it into a scenario (or use `model: {{osim: {file}}}` there). Frames: biooc's e1, e2, e3
# are OpenSim's ground z, x, y (same origin); a body's directors d1, d2, d3 are its OpenSim
# axes z, x, y at its mass centre, so points are (z, x, y) of the OpenSim location minus the
# mass centre, in m. Joint angle theta = scale q + offset for each OpenSim coordinate q.
# Muscles: biooc's Hill model with a rigid tendon (f_max = max_isometric_force, l_opt =
# optimal_fiber_length, v_max = -max_contraction_velocity l_opt); ellipsoids become spheres
# (radius: the smallest semi-axis; kind: ellipsoid wraps the ellipsoid, its semi-axes along
# its axes in the body's directors). Each comment names the element the numbers come from.
"""


def _flow(entry) -> str:
    if not isinstance(entry, (dict, list)):
        return json.dumps(entry)  # a JSON scalar is a YAML scalar
    text = yaml.safe_dump(entry, default_flow_style=True, width=10_000, sort_keys=False)
    return text.strip()


def model_yaml(imported: ImportedModel, file: str) -> str:
    """YAML text of ``{model: ...}`` with comments naming the sources."""
    m, src = imported.model, imported.sources
    lines = [_HEADER.format(file=file, name=imported.name).rstrip("\n")]
    if imported.dropped:
        lines.append(f"# dropped (no effect on the mechanics): {', '.join(imported.dropped)}")
    lines.append("model:")
    lines.append(f"  source: {_flow(m['source'])}")
    gravity = f"  gravity: {_flow(m['gravity'])}"
    lines.append(gravity + (f"  # {src['gravity']}" if "gravity" in src else ""))
    lines.append(f"  reference_point: {_flow(m['reference_point'])}")
    for section, key in (("bodies", "bodies"), ("joints", "joints"),
                         ("wrap_surfaces", "wrap_surfaces"), ("muscles", "muscles")):  # fmt: skip
        entries = m.get(section) or []
        if not entries:
            lines.append(f"  {section}: []")
            continue
        lines.append(f"  {section}:")
        for e in entries:
            where = src.get(f"{key}.{e['name']}")
            if where:
                lines.append(f"    # {where}")
            for c in e.get("coordinates") or []:
                where = src.get("coordinates." + c["name"])
                if where:
                    lines.append(f"    # {where}")
            lines.append(f"    - {_flow(e)}")
    return "\n".join(lines) + "\n"


def write_model_yaml(model: str | Path, output: str | Path | None = None) -> tuple[str, str | None]:
    """Import ``model`` and return its YAML and the warning line about dropped elements (or
    None); with ``output``, also write the YAML there (atomically).

    Raises
    ------
    ScenarioError
        As :func:`biooc.scenario.osim.import_osim`.
        Also if the output cannot be written.
    """
    imported = import_osim(model)
    text = model_yaml(imported, Path(model).name)
    if output is not None:
        out = Path(output)
        tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
        try:
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, out)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            msg = f"cannot write {out}: {exc.strerror or exc}"
            raise ScenarioError(msg) from None
    return text, imported.warning()
