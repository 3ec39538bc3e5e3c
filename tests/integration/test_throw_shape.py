"""The shapes of the optimal throw and shot put (Maas 2014, 9.2.4), on the shipped scenarios.

Thesis, 9.2.4.1: "momentum is gained by taking the arm far back. Then, the arm is usually
pulled fast forward like a pitch with the elbow ahead". 9.2.4.2: "The gaining of momentum,
which is typical for long throw motions, is not observable anymore and [...] the heavy shot is
held close to the neck during a long part of the motion. During the last steps of the motion,
the arm pushes forward explosively." Each is measured here on the N = 15 optima of
``scenarios/throw.yaml`` and ``scenarios/shotput.yaml``, with the shoulder (at the origin,
next to the neck) as the reference point and the throw direction (e2 + e3)/sqrt(2) of (7.14).

These problems have several local optima, and round-off decides which one the scenario's
guess leads to, so each shape is asserted in a form that holds on every optimum the guess
reached in the runs below (and, for most, on every optimum found at all), and the shipped
optimum's objective is held to the best known plus a margin.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from biooc.scenario.build import build_chain
from biooc.scenario.load import load_scenario
from tests.optimum import assert_no_worse_than_best_known

DIRECTION = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)

# Best-known objectives (minus the final hand speed along DIRECTION, m/s) at N = 15 and the
# margin that admits every optimum the guess reached, with the shipped wrapping paths (since
# 2026-12-24, in joint space). From `python -m biooc.bench --multistart 13 --problems
# throw,shotput` (seeds 1-12 perturbed by 0.1) and 12 round-off starts (`--perturbation
# 1e-9`) on 2026-12-24 (casadi 3.8.2, Ipopt 3.14.19, MUMPS; AMD EPYC, the casadi wheel's
# OpenBLAS), and the 16-start table (tests/data/starts_table.json):
#   throw: 0.1 starts -12.813 (seed 11) and -11.811; round-off starts -13.475 (seed 5) and
#   -11.811 (the other 12, the guess among them: +12 %); the table -12.813 (6 of 16)
#   shotput: 0.1 starts -5.808 (seed 2) to -5.368 (seed 6 at 3000 iterations); the guess
#   -5.784, the round-off starts -5.784 to -5.704 (+1.8 %); the table -5.808
# With straight paths (2026-12-17) they were -13.462 and -5.761.
BEST_KNOWN = {"throw": (-13.475, 0.15), "shotput": (-5.808, 0.05)}


def _motion(path):
    """(hand centre of mass, elbow centre, elbow flexion in deg) per node."""
    with h5py.File(path, "r") as f:
        q = np.asarray(f["q"])
        hand = np.asarray(f["bodies/hand/com"])
        flexion = np.degrees(np.asarray(f["joints/elbow/angle"])[:, 0])
        resolved = str(f["scenario"].attrs["resolved"])
    spec = load_scenario(f"{path}:scenario", text=resolved).spec
    chain = build_chain(spec.model)
    elbow_joint = next(j for j in spec.model.joints if j.name == "elbow")
    elbow = np.array(
        [chain.body_point_numeric(qn, "upper_arm", np.array(elbow_joint.point_parent)) for qn in q]
    )
    return hand, elbow, flexion


@pytest.fixture(scope="module")
def throw(shipped_results):
    return _motion(shipped_results["throw"])


@pytest.fixture(scope="module")
def shot(shipped_results):
    return _motion(shipped_results["shotput"])


@pytest.mark.parametrize("name", sorted(BEST_KNOWN))
def test_shipped_optimum_is_no_worse_than_the_best_known(shipped_results, name):
    with h5py.File(shipped_results[name], "r") as f:
        assert f["solver"].attrs["status"] == "Solve_Succeeded"
        objective = float(f["solver"].attrs["objective"])
    best, margin = BEST_KNOWN[name]
    assert_no_worse_than_best_known(objective, best, margin, name)


def _backswing(hand: np.ndarray) -> float:
    """How far (m) the hand goes back along the throw direction before it is thrown."""
    s = hand @ DIRECTION
    return float(s[0] - s.min())


def test_throw_takes_the_arm_far_back_then_forward(throw):
    hand, _, _ = throw
    s = hand @ DIRECTION
    back = _backswing(hand)
    k = int(np.argmin(s))
    print(f"\nthrow: hand back {back:.3f} m along the throw direction (node {k}), "
          f"then forward {s[-1] - s[k]:.3f} m")  # fmt: skip
    # measured on the optima of the guess: 0.314 m back at node 10 of 15, then 0.620 m
    # forward (-12.778); 0.312 and 0.668 (-11.781); on the other optima found 0.200-0.225 back
    # at node 10 or 12, then 0.476-0.581
    assert back > 0.15
    assert 0.3 * len(s) < k < len(s) - 2  # the backswing is a phase, not the last step
    assert s[-1] - s[k] > 2 * back * 0.9


def test_throw_elbow_leads_the_hand_forward(throw):
    hand, elbow, _ = throw
    lead = (elbow - hand) @ DIRECTION  # > 0: the elbow is ahead of the hand
    k = int(np.argmin(hand @ DIRECTION))  # the end of the backswing
    print(f"\nthrow: elbow ahead of the hand along the throw direction by {lead.round(3)} m")
    # measured: ahead at nodes 8-14, by up to 0.19 m (-12.778, the guess's usual optimum); at
    # nodes 9-12, by up to 0.075 m (-11.781, which the guess also reached); the hand passes
    # the elbow in the last step or three
    assert lead.max() > 0.05
    assert (lead[k : k + 3] > 0).all()  # the elbow leads as the forward swing starts
    assert lead[-1] < 0  # and the hand whips past at release


def test_shot_is_held_near_the_neck_then_pushed(shot, throw):
    hand, _, flexion = shot
    r = np.linalg.norm(hand, axis=1)  # distance from the shoulder
    k = int(np.argmin(r))
    near = np.flatnonzero(r < 0.3)
    print(f"\nshot: hand within 0.3 m of the shoulder at {near.size} of {len(r)} nodes, closest "
          f"{r[k]:.3f} m (node {k}, elbow flexed {flexion[k]:.0f} deg); then pushed to "
          f"{r[-1]:.3f} m, elbow extending to {flexion[-1]:.0f} deg; backswing "
          f"{_backswing(hand):.3f} m (throw {_backswing(throw[0]):.3f} m)")  # fmt: skip
    # measured: 9 of 16 nodes within 0.3 m, closest 0.099 m at node 12 with the elbow at
    # 168 deg; then 0.295 m and 134 deg at the end; backswing 0.058 m against 0.313 m (-5.653).
    # On every shot put optimum found: 7-9 nodes within 0.3 m, closest 0.099-0.115 m at node
    # 11 or 12 with the elbow at 159-168 deg, then out by 0.19-0.31 m and 33-59 deg; backswing
    # 0.045-0.068 m against the throws' 0.200-0.314 m
    assert near.size >= len(r) // 3  # close during a long part of the motion
    assert r[k] < 0.15 and flexion[k] > 140
    assert len(r) - 5 <= k < len(r) - 1  # the push takes the last steps
    assert r[-1] - r[k] > 0.15 and flexion[k] - flexion[-1] > 20  # the elbow extends
    # no gaining of momentum by a backswing
    assert _backswing(hand) < 0.5 * _backswing(throw[0])


# -- how fast, and is it physical ---------------------------------------------------------------
def test_unbounded_shot_put_gains_speed_from_integrator_error():
    """Without the per-step increment bound the N = 15 shot is 50 % faster, but one of its
    steps is 15 cm away from what the continuous dynamics do over that interval; with the
    shipped 20 deg bound every step is within 5 mm (tests/results/test_checks.py): the bound
    keeps the optimum physical."""
    from biooc.bench.refinement import throw_speed_study

    [row] = throw_speed_study(cases=(("shotput", 15, None),))
    print(f"\nshotput N=15 unbounded: {row}")
    # measured: 8.57 m/s, worst step 0.152 m; bounded 5.65 m/s, 0.0049 m. The bounds admit
    # every optimum found (best known 10.742 m/s): from the guess (both kernels, both
    # transcriptions) and 8 round-off starts 8.568-10.721 m/s, worst steps 0.133-0.205 m;
    # from seeds 2-7 perturbed by 0.1 (as for BEST_KNOWN) 8.409-10.742 m/s, 0.131-0.212 m
    assert row["status"] == "Solve_Succeeded"
    assert row["final_speed_m_s"] > 8.0 and row["max_interval_defect_m"] > 0.1


@pytest.mark.slow
@pytest.mark.parametrize(("name", "minimum"), [("throw", 15.0), ("shotput", 6.5)])
def test_fine_variant_is_faster_and_physical(name, minimum):
    """The shipped ``fine`` variants (N = 60 over the same durations, 2571 deg/s) are faster
    than every N = 15 optimum found (BEST_KNOWN: 13.475 and 5.808 m/s with wrapping paths) and
    physical, every step within about 1 mm of the continuous dynamics. (The speeds below were
    measured with straight paths; with wrapping ones this slow test was not run again.)

    Measured at 757d652 (2026-12-17): throw 16.78 m/s from the guess (both OpenBLAS kernels,
    6 of 8 round-off starts), 17.79 and 18.15 m/s (the optimum the guess reached at 8cf5843);
    shot 7.15 m/s from the guess, 7.09-7.28 over 8 round-off starts; worst steps 0.4-1.1 mm.
    So the minimum is a bound that every one of them meets, not one run's speed."""
    from biooc.bench.refinement import throw_speed_row

    row = throw_speed_row(name, variant="fine")
    print(f"\n{name} fine: {row}")
    assert row["steps"] == 60 and row["status"] == "Solve_Succeeded"
    assert row["final_speed_m_s"] > minimum and row["max_interval_defect_m"] < 2e-3
