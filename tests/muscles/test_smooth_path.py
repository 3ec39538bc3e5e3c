"""The smooth elbow path (:mod:`biooc.muscles.smooth_path`) on the shipped arm's surfaces
(``model.muscle_path: smooth``): against the optimisation-based path (6.25), its continuity
across contact, the screening of surfaces a muscle cannot touch, a moment-arm sweep without
jumps, and an optimal control solve with the exact Hessian."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from biooc.muscles.moment_arms import sweep_moment_arms
from biooc.muscles.reference_path import reference_path
from biooc.muscles.smooth_path import smooth_path_function
from biooc.muscles.wrap import Cylinder, Sphere
from biooc.scenario.build import build_chain, build_muscles, build_problem
from biooc.scenario.load import load_scenario
from tests.muscles.numpy_muscles import ARM_LIFT


def smooth_spec(path=ARM_LIFT, variant=None):
    spec = load_scenario(path, variant=variant).spec
    spec.model.muscle_path = "smooth"
    return spec


@pytest.fixture(scope="module")
def arm():
    spec = smooth_spec()
    chain = build_chain(spec.model)
    muscles = build_muscles(spec.model)
    assert {m.geometry.path for m in muscles} == {"smooth"}
    th = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(th)
    inputs = [ca.vertcat(*[ca.vec(a) for a in m.geometry.smooth_inputs(chain, q)]) for m in muscles]
    return chain, muscles, ca.Function("inputs", [th], [ca.horzcat(*inputs)])


def _split(a: np.ndarray):
    """The inputs of smooth_path_function from one stacked column."""
    return (a[0:3], a[3:6], a[6:9], a[9:12], a[12], a[13], a[14:17], a[17:20], a[20], a[21],
            a[22:25], a[25])  # fmt: skip


def _segment_distance(x, c, a, h) -> float:
    t = np.clip((x - c) @ a, -h, h)
    return float(np.linalg.norm(x - c - t * a))


def _angle_deg(u, v) -> float:
    return float(np.degrees(np.arccos(np.clip(u @ v / np.linalg.norm(u), -1.0, 1.0))))


def test_agrees_with_the_optimisation_based_path(arm):
    """150 random elbow postures x 7 muscles: the length within 0.5 % of the shortest
    polyline (6.25) everywhere an end point lies outside the other segment's bone, the
    force directions within 2 deg on at least 95 % (PT and SUP, wrapping the radius near
    the elbow where the bone's window hands over to the sphere, differ by up to 10 deg)."""
    chain, muscles, inputs = arm
    f = smooth_path_function()
    sl = chain.dof_slices["elbow"]
    rng = np.random.default_rng(1)
    rel, ang, inside, touched, unconverged = [], [], 0, 0, 0
    for _ in range(150):
        theta = np.zeros(chain.n_dof)
        theta[sl] = np.radians([rng.uniform(0, 150), rng.uniform(-90, 90)])
        stacked = np.asarray(inputs(theta))
        for k in range(len(muscles)):
            args = _split(stacked[:, k])
            p1, p2, c1, a1, r1, h1, c2, a2, r2, h2, cs, rs = args
            if (
                min(_segment_distance(p2, c1, a1, h1) - r1, _segment_distance(p1, c2, a2, h2) - r2)
                < 0
            ):
                inside += 1  # BRA's insertion inside the humerus beyond 140 deg flexion
                continue
            length, d1, d2, excess = (np.asarray(v).ravel() for v in f(*args))
            touched += bool(excess.max() > 1e-9)
            obstacles = [Cylinder(c1, a1, r1, h1), Cylinder(c2, a2, r2, h2), Sphere(cs, rs)]
            ref = reference_path(p1, p2, obstacles, n_nodes=60)
            if not ref.converged:  # the reference's own Ipopt (TRI about the sphere)
                unconverged += 1
                continue
            rel.append(abs(length[0] - ref.length) / ref.length)
            ang.append(max(_angle_deg(d1, ref.direction_p1), _angle_deg(d2, ref.direction_p2)))
    rel, ang = np.array(rel), np.array(ang)
    print(
        f"\n{rel.size} paths ({touched} touching a surface, {inside} with an end inside a bone, "
        f"{unconverged} without a converged reference): length max "
        f"{100 * rel.max():.3f} %, p99 {100 * np.percentile(rel, 99):.3f} %; direction p95 "
        f"{np.percentile(ang, 95):.2f} deg, max {ang.max():.2f} deg"
    )
    assert inside <= 0.02 * 150 * len(muscles)
    assert unconverged <= 0.01 * 150 * len(muscles)
    assert touched >= 100  # the comparison covers wrapping, not only straight lines
    assert rel.max() <= 0.005
    assert np.mean(ang <= 2.0) >= 0.95


def test_length_is_c1_across_the_contact_onset():
    """A line sweeping past the sphere: the length's derivative has no jump (C1) where the
    path starts to wrap, while the second derivative does."""
    f = smooth_path_function()
    far = np.array([1e3, 1e3, 1e3])  # cylinders out of the way
    axis, r = np.array([0.0, 0.0, 1.0]), 0.01

    def length(y):
        p1, p2 = np.array([-0.1, y, 0.0]), np.array([0.1, y, 0.0])
        out = f(p1, p2, far, axis, r, 0.1, far, axis, r, 0.1, np.zeros(3), 0.02)
        return float(out[0]), float(np.asarray(out[3]).ravel()[2])

    ys = np.linspace(0.019, 0.021, 2001)  # the line touches at y = 0.02
    values = np.array([length(y) for y in ys])
    slope = np.gradient(values[:, 0], ys)
    assert values[ys < 0.0199, 1].min() > 0 and values[ys > 0.0201, 1].max() == 0
    assert np.abs(np.diff(slope)).max() < 1e-3  # no jump in dl/dy across the onset


def test_screening_leaves_the_lengths_unchanged(arm):
    """The surfaces screened out for arm_lift's elbow range contribute nothing inside it."""
    chain, _muscles, _ = arm
    screened = build_problem(smooth_spec().with_steps(6)).problem.muscles
    assert any(not all(m.geometry.surfaces) for m in screened)
    full = [
        dataclasses.replace(m, geometry=dataclasses.replace(m.geometry, surfaces=(True,) * 3))
        for m in screened
    ]
    th = ca.SX.sym("theta", chain.n_dof)
    q = chain.configuration(th)

    def lengths(ms):
        return ca.Function("l", [th], [ca.vertcat(*[m.geometry.length(chain, q) for m in ms])])

    a, b = lengths(screened), lengths(full)
    sl = chain.dof_slices["elbow"]
    rng = np.random.default_rng(3)
    for _ in range(400):
        theta = np.zeros(chain.n_dof)
        theta[sl] = np.radians([rng.uniform(0, 150), rng.uniform(-90, 90)])
        assert np.array_equal(np.asarray(a(theta)), np.asarray(b(theta)))


def test_moment_arms_do_not_jump(arm):
    """Over the elbow's range the smooth paths' moment arms change between neighbouring grid
    points (5 deg flexion, 10 deg pronation) by at most 2 mm more than the straight lines' (a
    path flipping sides jumps by centimetres): contact comes in continuously, and
    ``biooc muscles`` flags nothing."""
    chain, muscles, _ = arm
    smooth = sweep_moment_arms(chain, muscles)
    spec = load_scenario(ARM_LIFT).spec
    spec.model.muscle_path = "line"
    line = sweep_moment_arms(chain, build_muscles(spec.model))
    for axis in (1, 2):
        for arms in ("arm_flexion", "arm_pronation"):
            step = np.abs(np.diff(getattr(smooth, arms), axis=axis)).max()
            reference = np.abs(np.diff(getattr(line, arms), axis=axis)).max()
            assert step <= reference + 0.002, (arms, axis, step, reference)
    assert smooth.jumps() == []


def test_arm_lift_solves_with_smooth_paths_and_keeps_the_structure():
    """arm_lift at 10 steps with smooth paths and the exact Hessian: Ipopt succeeds, the
    discrete momentum balance and the constraints hold on the stored trajectory, the muscles
    wrap somewhere, activations stay in their bounds and tensions are non-negative."""
    from biooc.solve.driver import solve_problem, solver_options

    spec = smooth_spec()
    setup = build_problem(spec.with_steps(10))
    motion = solve_problem(setup, solver_options(spec), guess=spec.solver.initial_guess)
    res, d = motion.result, motion.diagnostics
    print(f"\n{res.status}, {res.iterations} iterations, {res.wall_time_s:.1f} s, {res.objective}")
    assert res.status == "Solve_Succeeded"
    assert "hess_lag" not in str(res.options)  # the exact Hessian, not the frozen one
    L = np.abs(d.angular_momentum).max()
    assert d.max_momentum_residual <= 1e-9 * L
    assert d.max_constraint_residual <= 1e-12
    assert motion.final_point_error <= 1e-8
    act = np.array([s["activation"] for s in motion.muscles.values()])
    assert act.min() >= 0.0 and act.max() <= 1.0
    assert min(s["force"].min() for s in motion.muscles.values()) >= 0.0
    kinds = {k for s in motion.muscles.values() for k in s["path_kind"]}
    assert kinds - {b"line"}  # some path wraps a surface


def test_the_screening_compiled_through_the_cache_screens_the_same(tmp_path, monkeypatch):
    """The screening's grid function is compiled through the cache where a compiler is (it
    took 0.7-1.2 s of every arm command in CasADi's virtual machine); the surfaces it keeps are
    those of the uncompiled one, for two shipped wrapping scenarios' joint ranges."""
    from biooc.transcription import cache_compile, cache_store
    from tests.conftest import SCENARIOS

    if cache_compile.compiler() is None:
        pytest.skip("needs a C compiler")
    specs = [smooth_spec(SCENARIOS / f"{n}.yaml").with_steps(6) for n in ("arm_lift", "throw")]
    plain = [[m.geometry.surfaces for m in build_problem(s).problem.muscles] for s in specs]
    root = tmp_path / "cache"
    monkeypatch.setenv("BIOOC_CACHE_DIR", str(root))
    monkeypatch.setenv("BIOOC_COMPILE", "wait")
    compiled = [[m.geometry.surfaces for m in build_problem(s).problem.muscles] for s in specs]
    assert compiled == plain
    grids = [e for e in cache_store.entries(root) if e.name == "excess_grid"]
    assert grids and all(e.compiled for e in grids)
    # the verdicts are kept too (one per scenario's range), and read back the same
    verdicts = [e for e in cache_store.entries(root) if e.name == "value of excess_grid"]
    assert len(verdicts) == len(specs)
    again = [[m.geometry.surfaces for m in build_problem(s).problem.muscles] for s in specs]
    assert again == plain
