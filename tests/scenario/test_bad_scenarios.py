"""Malformed scenario files (``tests/data/bad/``) as a user meets them on the command line:
exit code 2, one line naming the file and the field, no traceback, no result file.

Every file is read by ``biooc solve`` (or ``biooc simulate`` for the forward-simulation ones)
in-process; two go through a real process as well, to prove nothing reaches stderr but the
one line. The parse failures happen before CasADi builds anything, so the whole table takes
about a second.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from biooc.cli import app
from biooc.scenario.limits import MAX_FILE_BYTES

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"

# file -> (command, fragment the message must contain: the field path, or for a file-level
# error what is wrong with the file)
EXPECTED: dict[str, tuple[str, str]] = {
    "activation_bounds_inverted.yaml": ("solve", "problem.activation_bounds"),
    "alias_bomb.yaml": ("solve", "alias bomb"),
    "attachment_inside_bone.yaml": ("solve", "model.muscles[0].origin.point: the origin lies"),
    "binary.yaml": ("solve", "binary file"),
    "bodies_is_a_mapping.yaml": ("simulate", "model.bodies: expected a list"),
    "cardan_axes_not_orthogonal.yaml": ("solve", "model.joints[1].axes"),
    "comments_only.yaml": ("solve", "the file is empty"),
    "director_min_above_max.yaml": ("solve", "problem.final.directors[0].min"),
    "dt_range_excludes_duration.yaml": ("solve", "problem.dt_range: the time step range"),
    "dt_range_inverted.yaml": ("solve", "problem.dt_range"),
    "duplicate_key.yaml": ("solve", "duplicate key 'duration'"),
    "duration_not_multiple_of_dt.yaml": ("simulate", "simulation.duration"),
    "empty.yaml": ("solve", "the file is empty"),
    "huge_simulation.yaml": ("simulate", "simulation.dt"),
    "huge_steps.yaml": ("solve", "problem.steps: at most"),
    "inertia_triangle.yaml": ("simulate", "model.bodies[1].inertia"),
    "infinite_density.yaml": ("simulate", "model.bodies[2].density: expected a finite number"),
    "joint_limit_lower_above_upper.yaml": ("solve", "problem.joint_limits.elbow.min_deg[0]"),
    "latin1.yaml": ("solve", "not UTF-8"),
    "length_is_a_list.yaml": ("solve", "model.bodies[0].shape.length: expected a number"),
    "load_wrong_width.yaml": ("simulate", "simulation.loads[0].torque"),
    "name_with_slash.yaml": ("solve", "name: may contain only"),
    "nan_mass.yaml": ("simulate", "model.bodies[1].mass: expected a finite number (got nan)"),
    "negative_length.yaml": ("solve", "model.bodies[1].shape.length: must be > 0 (got -0.26)"),
    "negative_mass.yaml": ("simulate", "model.bodies[1].mass: must be > 0 (got -1.5)"),
    "output_outside_directory.yaml": ("solve", "output.file"),
    "python_object_tag.yaml": ("solve", "tag '!!python/object/apply:os.system' is not allowed"),
    "recursive_alias.yaml": ("solve", "recursive alias"),
    "schema_version_2.yaml": ("solve", "biooc:"),
    "steps_float.yaml": ("solve", "problem.steps: expected an integer (got 26.5)"),
    "steps_not_a_number.yaml": ("solve", "problem.steps: expected an integer (got 'many')"),
    "syntax_tab_indent.yaml": ("solve", "YAML syntax error"),
    "syntax_unclosed_bracket.yaml": ("solve", "YAML syntax error"),
    "top_level_list.yaml": ("solve", "the top level must be a mapping"),
    "unknown_body_in_target.yaml": ("solve", "problem.final.points[0].body"),
    "unknown_criterion.yaml": ("solve", "problem.criteria.effrt"),
    "unknown_joint_in_actuation.yaml": ("solve", "problem.actuation.elbw"),
    "unknown_joint_in_limits.yaml": ("solve", "problem.joint_limits.wrst"),
    "unknown_joint_key.yaml": ("solve", "model.joints[0].point_chlid"),
    "unknown_load_joint.yaml": ("simulate", "simulation.loads[0].joint"),
    "unknown_muscle_body.yaml": ("solve", "model.muscles[0].origin.body"),
    "unknown_parent_body.yaml": ("solve", "model.joints[1].parent"),
    "unknown_shape_kind.yaml": ("solve", "model.bodies[2].shape.kind"),
    "unknown_solver_key.yaml": ("solve", "solver.tolerance"),
    "unknown_top_level_key.yaml": ("solve", "did you mean 'problem'"),
    "unreachable_target.yaml": ("solve", "problem.final.points[0].target"),
    "unreachable_target_just_beyond.yaml": ("solve", "beyond the reach of the chain"),
    "variant_name_traversal.yaml": ("simulate", "variants: variant name"),
    "zero_radius.yaml": ("solve", "model.bodies[0].shape.radius: must be > 0 (got 0)"),
}


def test_every_bad_file_is_listed():
    on_disk = sorted(p.name for p in BAD.iterdir())
    assert on_disk == sorted(EXPECTED)
    assert len(on_disk) >= 30


def _assert_clean_failure(stderr: str, exit_code: int, name: str, fragment: str) -> None:
    assert exit_code == 2, stderr
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ")
    assert name in lines[0]
    assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_scenario_is_refused(name, tmp_path, monkeypatch):
    command, fragment = EXPECTED[name]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()  # where the default output would go
    start = time.perf_counter()
    result = CliRunner().invoke(app, [command, str(BAD / name)])
    elapsed = time.perf_counter() - start
    _assert_clean_failure(result.stderr, result.exit_code, name, fragment)
    assert result.stdout == ""
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert written == ["results"]  # no result, no temporary file
    assert elapsed < 5  # refused while reading, before any model is built


def test_oversize_file_is_refused_unread(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text("# padding\n" * (MAX_FILE_BYTES // 10 + 10))
    result = CliRunner().invoke(app, ["solve", str(path)])
    _assert_clean_failure(result.stderr, result.exit_code, "huge.yaml", "larger than")


@pytest.mark.parametrize("name", ["alias_bomb.yaml", "python_object_tag.yaml"])
def test_bad_scenario_in_a_real_process(name, tmp_path):
    out = tmp_path / "out.h5"
    proc = subprocess.run(
        [sys.executable, "-m", "biooc", "solve", str(BAD / name), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    _assert_clean_failure(proc.stderr, proc.returncode, name, EXPECTED[name][1])
    assert proc.stdout == ""
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_too_many_bodies(tmp_path):
    bodies = "".join(
        f"    - {{name: b{i}, shape: {{kind: cylinder, length: 0.1, radius: 0.01}}}}\n"
        for i in range(60)
    )
    joints = "".join(
        f"    - {{name: j{i}, type: revolute, parent: {'ground' if i == 0 else f'b{i - 1}'}, "
        f"child: b{i}, axis: [1, 0, 0]}}\n"
        for i in range(60)
    )
    path = tmp_path / "many.yaml"
    path.write_text(
        f"biooc: 1\nname: many\nmodel:\n  bodies:\n{bodies}  joints:\n{joints}"
        "simulation: {dt: 0.01, duration: 0.1}\n"
    )
    result = CliRunner().invoke(app, ["simulate", str(path)])
    _assert_clean_failure(result.stderr, result.exit_code, "many.yaml", "model.bodies: at most 50")


def test_a_target_at_full_stretch_is_reachable(tmp_path):
    """reach's chain is 0.30 + 0.26 + 0.09 = 0.65 m long from the shoulder to the hand's
    centre of mass: a target 0.65 m straight down loads, 0.70 m does not (bad/ file)."""
    from biooc.scenario.load import load_scenario

    text = (BAD.parents[2] / "scenarios" / "reach.yaml").read_text()
    path = tmp_path / "stretch.yaml"
    path.write_text(text.replace("target: [0.05, 0.40, -0.15]", "target: [0, 0, -0.65]"))
    assert load_scenario(path).spec.problem.final.points[0].target == (0, 0, -0.65)
