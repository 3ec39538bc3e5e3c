"""``biooc check``: each result file checked by the checks of its
:class:`~biooc.results.stored.Kind` (:mod:`biooc.results.checks` for a director result,
:mod:`biooc.examples.checks` for a muscle example), one line per problem or one ``sound``
line per file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from biooc.examples.checks import check_example
from biooc.results.checks import CheckReport, check_result
from biooc.results.read import read_result, read_unsound_reasons
from biooc.results.replay import REPLAY_REFINE, REPLAY_RTOL
from biooc.results.stored import Kind


def check_file(path: str | Path, replay: bool = False) -> CheckReport:
    """Check one result file by the checks of its kind; an unsound file (NaN, Inf, shapes,
    sizes) is reported by its reasons, with nothing recomputed (issue 15.3).

    Raises
    ------
    ResultError
        The file cannot be read (missing, corrupt, not a biooc result) or its stored
        scenario does not rebuild.
    """
    path = Path(path)
    reasons = read_unsound_reasons(path)
    if reasons:
        return CheckReport(path, problems=reasons)
    if read_result(path, arrays=False).kind is Kind.MUSCLE_EXAMPLE:
        return check_example(path)
    return check_result(path, replay=replay)


def _replay_line(path: Path, r: dict) -> str:
    def part(prefix: str, label: str) -> str:
        text = (
            f"{label}: end effector {r[f'{prefix}_end_m']:.3e} m from the optimum at the end "
            f"(max {r[f'{prefix}_max_m']:.3e} m), joint rotation "
            f"{np.degrees(r[f'{prefix}_angle_rad']):.3g} deg ({r[f'{prefix}_angle_joint']})"
        )
        if f"{prefix}_target_miss_m" in r:
            text += f", {r[f'{prefix}_target_miss_m']:.3e} m off target"
        return text

    fine_label = f"variational at dt/{REPLAY_REFINE}"
    if "fine_end_m" in r:
        fine = part("fine", fine_label)
    else:
        fine = f"{fine_label}: not replayed, {r['fine_note']}"
    text = (
        f"{path}: replay: "
        + part("continuous", f"continuous dynamics (DOP853, rtol {REPLAY_RTOL:g})")
        + "; "
        + fine
    )
    if "continuous_activation_max" in r:
        text += (
            f"; activation ODE integrated with the mechanics: activations at most "
            f"{r['continuous_activation_max']:.3e} from the stored ones"
        )
    if "defect_max_m" in r:
        text += (
            f"; one interval of the continuous dynamics from each node: end effector at most "
            f"{r['defect_max_m']:.3e} m from the optimum's next node (interval "
            f"{r['defect_interval'] + 1})"
        )
    return text


def run_check(paths: list[Path], replay: bool = False, echo=print) -> bool:
    """``biooc check``: check every file, print one line per problem (or one ``sound`` line
    per file) and the replay figures; returns whether every file is sound.

    Raises
    ------
    ResultError
        A file cannot be read or its scenario does not rebuild (exit code 2).
    """
    sound = True
    for path in paths:
        report = check_file(path, replay=replay)
        if report.sound:
            figures = ", ".join(f"{k} {v:.1e}" for k, v in report.figures.items())
            echo(f"{path}: sound ({figures})")
        for problem in report.problems:
            echo(f"{path}: problem: {problem}")
        if report.replay is not None:
            echo(_replay_line(Path(path), report.replay))
        elif report.replay_note:
            echo(f"{path}: replay: not replayed, {report.replay_note}")
        sound = sound and report.sound
    return sound
