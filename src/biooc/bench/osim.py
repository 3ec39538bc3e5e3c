"""Reference table from OpenSim itself for an imported model (part of ``make bench``).

``python -m biooc.bench.osim --model models/arm26.osim --out tests/data/arm26_opensim.json``
needs the ``opensim`` package (the optional extra ``biooc[opensim]``); without it, it says so
and exits 0, so ``make bench`` runs everywhere. Run it in a process of its own: opensim's
libraries bundle a CasADi that clashes with the one biooc loads (``--playback STO`` prints
OpenSim's muscle lengths of a motion for the tests). At postures on a grid over the coordinate
ranges (6 x 5 = 30 for a model of two coordinates) it records OpenSim's muscle-tendon lengths
and moment arms, and the mass centre of every body; and the model's mass and mass centre at
the default posture. A posture where OpenSim's own length is not continuous in a coordinate
(second difference over +-0.25 deg above 0.5 mm; OpenSim's ellipsoid wraps jump) is flagged
per muscle, so that tests do not hold biooc to a jump.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

GRID = {1: (30,), 2: (6, 5), 3: (4, 3, 3), 4: (3, 3, 3, 3)}
"""Grid points per coordinate (30 postures in all) by the number of coordinates."""

JUMP_TOL = 5e-4
"""Second difference of a length (m) over +-:data:`JUMP_DEG` above which OpenSim's path is
flagged as not continuous at a posture."""
JUMP_DEG = 0.25


def _opensim():
    """The opensim module, with its log file sink removed (it would write opensim.log into
    the working directory) and only warnings and errors on the console."""
    import opensim as osim

    logger = getattr(osim, "Logger", None)
    if logger is not None:
        logger.removeFileSink()
        logger.setLevelString("warn")
    return osim


def reference_table(model_path: str | Path) -> dict:
    """The reference table of ``model_path`` computed by OpenSim (see the module docstring)."""
    osim = _opensim()

    model = osim.Model(str(model_path))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
    bodies = [model.getBodySet().get(i) for i in range(model.getBodySet().getSize())]
    com = model.calcMassCenterPosition(state)
    table: dict = {
        "model": Path(model_path).name,
        "opensim_version": osim.GetVersion() if hasattr(osim, "GetVersion") else "",
        "mass": model.getTotalMass(state),
        "mass_center": [com.get(i) for i in range(3)],
        "coordinates": [c.getName() for c in coords],
        "muscles": [m.getName() for m in muscles],
        "postures": [],
    }

    def lengths(values):
        for c, v in zip(coords, values, strict=True):
            c.setValue(state, v, False)
        model.assemble(state)
        model.realizePosition(state)
        return [m.getLength(state) for m in muscles]

    n = GRID.get(len(coords), (3,) * len(coords))
    axes = []
    for c, k in zip(coords, n, strict=True):
        lo, hi = c.getRangeMin(), c.getRangeMax()
        axes.append([lo + (hi - lo) * i / (k - 1) for i in range(k)])
    for values in itertools.product(*axes):
        lens = lengths(values)
        arms = {m.getName(): [m.computeMomentArm(state, c) for c in coords] for m in muscles}
        body_com = {}
        for b in bodies:
            p = b.findStationLocationInGround(state, b.getMassCenter())
            body_com[b.getName()] = [p.get(i) for i in range(3)]
        jumps = set()
        d = math.radians(JUMP_DEG)
        for i in range(len(coords)):
            lo = list(values)
            hi = list(values)
            lo[i] -= d
            hi[i] += d
            l_lo, l_hi = lengths(lo), lengths(hi)
            for m, a, b, c in zip(muscles, l_lo, lens, l_hi, strict=True):
                if abs(a - 2 * b + c) > JUMP_TOL:
                    jumps.add(m.getName())
        table["postures"].append({
            "q": list(values),
            "length": dict(zip(table["muscles"], lens, strict=True)),
            "moment_arm": arms,
            "body_mass_center": body_com,
            "opensim_discontinuous": sorted(jumps),
        })  # fmt: skip
    return table


def playback_lengths(model_path: str | Path, sto: str | Path, jump_deg: float = JUMP_DEG) -> dict:
    """OpenSim's muscle-tendon lengths (m) of a motion: each row of the .sto file, read by
    OpenSim's own ``TimeSeriesTable``, applied to the model's coordinates (by column name, in
    the units the header declares), and per row the muscles whose OpenSim length jumps within
    +-``jump_deg`` of it in a coordinate (as in the reference table, :data:`JUMP_DEG`)."""
    osim = _opensim()

    model = osim.Model(str(model_path))
    state = model.initSystem()
    table = osim.TimeSeriesTable(str(sto))
    labels = list(table.getColumnLabels())
    degrees = table.getTableMetaDataAsString("inDegrees").strip().lower() == "yes"
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
    out: dict = {"in_degrees": degrees, "lengths": {m.getName(): [] for m in muscles},
                 "opensim_discontinuous": []}  # fmt: skip

    def lengths(values):
        for c, v in zip(coords, values, strict=True):
            c.setValue(state, v, False)
        model.realizePosition(state)
        return [m.getLength(state) for m in muscles]

    d = math.radians(jump_deg)
    for i in range(table.getNumRows()):
        row = table.getRowAtIndex(i)
        values = [row[labels.index(c.getName())] for c in coords]
        values = [math.radians(v) for v in values] if degrees else values
        mid = lengths(values)
        for m, length in zip(muscles, mid, strict=True):
            out["lengths"][m.getName()].append(length)
        jumps = set()
        for k in range(len(coords)):
            lo, hi = list(values), list(values)
            lo[k] -= d
            hi[k] += d
            for m, a, b, c in zip(muscles, lengths(lo), mid, lengths(hi), strict=True):
                if abs(a - 2 * b + c) > JUMP_TOL:
                    jumps.add(m.getName())
        out["opensim_discontinuous"].append(sorted(jumps))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="models/arm26.osim")
    parser.add_argument("--out", default="tests/data/arm26_opensim_reference.json")
    parser.add_argument(
        "--playback", metavar="STO", help="print OpenSim's muscle lengths of a .sto motion (JSON)"
    )
    parser.add_argument(
        "--jump-deg", type=float, default=JUMP_DEG,
        help="with --playback: flag a row whose OpenSim length jumps within this many degrees",
    )  # fmt: skip
    args = parser.parse_args(argv)
    try:
        import opensim  # noqa: F401
    except ImportError:
        print(
            "bench.osim: the opensim package is not installed "
            "(pip install 'biooc[opensim]'); skipped"
        )
        return 0
    if args.playback:
        print(json.dumps(playback_lengths(args.model, args.playback, args.jump_deg)))
        return 0
    table = reference_table(args.model)
    Path(args.out).write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")
    flagged = sum(bool(p["opensim_discontinuous"]) for p in table["postures"])
    print(f"bench.osim: {len(table['postures'])} postures, {flagged} flagged -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
