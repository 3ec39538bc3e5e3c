"""What a worker's pipeline keeps between tasks: the problem setup of a resolved scenario and
the node functions of a model are built once, and what is kept gives what a new build gives."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

import biooc.transcription.nodes as nodes_module
from biooc.pipeline import Pipeline, structure_key
from biooc.solve.driver import recover
from biooc.transcription.problem import Criterion

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _counting(monkeypatch) -> list:
    built = []

    class Counting(nodes_module.NodeFunctions):
        def __init__(self, *args, **kw) -> None:
            built.append(args)
            super().__init__(*args, **kw)

    monkeypatch.setattr(nodes_module, "NodeFunctions", Counting)
    return built


def test_a_second_start_builds_neither_the_setup_nor_the_node_functions(monkeypatch):
    """Two starts of arm_lift (wrapped muscles) on one worker, then the same model with
    another objective (compare's criteria): one setup per resolved scenario, one set of node
    functions, and the transcription's structure key is the one a new build gives."""
    built = _counting(monkeypatch)
    pipe = Pipeline()
    path = SCENARIOS / "arm_lift.yaml"
    first = pipe.build(pipe.load(path, steps=4))
    tr, was_built = pipe.transcription(first.problem)
    assert was_built and len(built) == 1
    again = pipe.build(pipe.load(path, steps=4))
    assert again is first
    view, was_built = pipe.transcription(again.problem)
    assert not was_built and len(built) == 1 and view.nlp is tr.nlp
    other = dataclasses.replace(first.problem, criteria=[Criterion("activation", 1.0)])
    tr_other, was_built = pipe.transcription(other)
    assert was_built and len(built) == 1 and tr_other.nodes is tr.nodes
    fresh = nodes_module.NodeFunctions(other, False)
    assert structure_key(other, fresh) == structure_key(other, tr_other.nodes)
    # another resolved scenario (another N) is built, but its model's node functions are kept
    longer = pipe.build(pipe.load(path, steps=5))
    assert longer is not first
    pipe.transcription(longer.problem)
    assert len(built) == 3  # the one above, and the one whose hash finds the kept set


def test_the_kept_muscles_and_mechanics_recover_what_new_ones_do():
    """recover() takes the muscle set and the discrete mechanics from the transcription's node
    functions; a transcription without them builds its own, with the same trajectory."""
    pipe = Pipeline()
    setup = pipe.build(pipe.load(SCENARIOS / "arm_lift.yaml", steps=4))
    problem = setup.problem
    tr, _ = pipe.transcription(problem)
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 0.05, tr.layout.size)
    traj, _, _, muscles = recover(problem, tr, x)
    new, _, _, muscles_new = recover(problem, dataclasses.replace(tr, nodes=None), x)
    np.testing.assert_array_equal(traj.q, new.q)
    np.testing.assert_array_equal(traj.lam, new.lam)
    np.testing.assert_array_equal(traj.p, new.p)
    assert muscles_new and set(muscles) == set(muscles_new)
    for name, states in muscles_new.items():
        for key, value in states.items():
            value = np.asarray(value)
            if value.dtype.kind == "f":
                np.testing.assert_array_equal(np.asarray(muscles[name][key]), value, err_msg=key)


def test_a_pipeline_keeps_only_the_latest_setups():
    """A sweep over many resolved scenarios on one worker: the oldest setups are dropped."""
    from biooc import pipeline as pipeline_module

    pipe = Pipeline()
    path = SCENARIOS / "reach.yaml"
    loads = [pipe.load(path, steps=4 + k) for k in range(pipeline_module.KEPT_SETUPS + 2)]
    setups = [pipe.build(loaded) for loaded in loads]
    assert len(pipe._setups) == pipeline_module.KEPT_SETUPS
    assert pipe.build(loads[-1]) is setups[-1]
    assert pipe.build(loads[0]) is not setups[0]  # dropped, built again
