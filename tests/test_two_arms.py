"""Two arms at once: an action moving two objects with no arm named gives each arm one, and
the two picks run side by side (free moves as one 14-DoF motion, straight moves checked
together); an object no arm alone can carry to its target is handed from arm to arm. The
real bimanual station carries both out, and the other objects stay put."""
from dataclasses import replace

import numpy as np
import pytest

from planners.actions import Action
from planners.motion.planner import planner_for
from planners.motion.results import PlanFailure
from planners.motion.scheduling import stage
from planners.motion.steps import Step
from station.layout import planning_scene
from conftest import judge
from tests.test_motion_clutter import _state, run_action

OBJECTS = {"red block": (0.45, 0.3), "green block": (0.42, -0.32), "bottled water": (0.5, 0.0)}
ACTION = Action(("red block", "green block"), "bins")


@pytest.fixture(scope="module")
def planner():
    return planner_for("bimanual", planning_scene("bimanual"))


def test_two_picks_run_at_once_and_succeed_in_physics(planner):
    plan = planner.plan(ACTION, _state(OBJECTS))
    assert plan.success, plan.solver_stats
    starts = {(p.name, p.robot): p.start for p in plan.trajectories}
    assert starts["approach", "iiwa_left"] == starts["approach", "iiwa_right"] == 0.0
    assert starts["transfer", "iiwa_left"] == starts["transfer", "iiwa_right"] > 0.0
    # The control: the same phases one after another take far longer.
    one_by_one = sum(p.trajectory.end_time() for p in plan.trajectories)
    assert plan.duration < 0.6 * one_by_one

    run = run_action("bimanual", OBJECTS, ACTION)
    assert run.finish == "all steps done", run.finish
    assert run.timings["sim_time_s"] < one_by_one  # done in less simulated time than the phases one by one take
    final = run.final_state()
    entry = {"object": list(ACTION.objects), "target": ACTION.target}
    assert judge.state_satisfies(final, entry)
    # Negative cases: a block left where it stood is not "in the bins"; either bin counts for each.
    left_out = {**final.objects, "green block": replace(final.objects["green block"], position=run.start["green block"])}
    assert not judge.state_satisfies(replace(final, objects=left_out), entry)
    one_bin = {**final.objects, "green block": final.objects["red block"]}
    assert judge.state_satisfies(replace(final, objects=one_bin), entry)
    assert run.moved("bottled water") < 0.01


def test_a_rod_no_arm_alone_can_carry_is_handed_from_arm_to_arm_in_physics(planner):
    """The banana lies where only the left arm reaches, the right bin only the right arm
    reaches: the left takes it by one end, both arms move to the hand-over at once, the
    right takes the other end before the left lets go, and the right drops it in its bin."""
    objects, action = {"banana": (0.5, 0.3), "red block": (0.45, -0.25)}, Action(("banana",), "right bin")
    plan = planner.plan(action, _state(objects))
    assert plan.success, plan.solver_stats
    at = {(p.name, p.robot): p for p in plan.trajectories}
    assert at["hand-over", "iiwa_left"].start == at["meet", "iiwa_right"].start  # one 14-DoF motion
    assert at["take", "iiwa_right"].gripper and at["take", "iiwa_right"].end <= at["let go", "iiwa_left"].start
    assert not at["let go", "iiwa_left"].gripper
    run = run_action("bimanual", objects, action)
    assert run.finish == "all steps done", run.finish
    assert judge.state_satisfies(run.final_state(), {"object": "banana", "target": "right bin"})
    assert run.moved("red block") < 0.01


def test_an_object_too_short_for_two_hands_is_not_handed_over(planner):
    plan = planner.plan(Action(("red block",), "right bin"), _state({"red block": (0.5, 0.3)}))
    assert not plan.success and plan.reason == "unreachable"
    assert "cannot be handed from arm to arm" in plan.solver_stats["hand_over"]


@pytest.mark.parametrize("gap, ok", [(0.04, False), (0.3, True)])
def test_straight_moves_taken_together_are_verified_together(planner, gap, ok):
    """Each arm's straight reach is free on its own; 4 cm apart the two hands collide."""
    scene, q = planner.scene, planner.scene.full_q({})
    steps = [Step("straight", "reach", scene, "iiwa_left", np.array([0.55, gap / 2, 0.25])),
             Step("straight", "reach", scene, "iiwa_right", np.array([0.55, -gap / 2, 0.25]))]
    for step in steps:
        stage(planner.steps, [step], q, {"phases": []})
    if ok:
        phases, _ = stage(planner.steps, steps, q, {"phases": []})
        assert [p.start for p in phases] == [0.0, 0.0]
    else:
        with pytest.raises(PlanFailure, match="together: collision .*iiwa_left.*iiwa_right"):
            stage(planner.steps, steps, q, {"phases": []})


def _one_after_another(plan) -> bool:
    return all(a.end <= b.start + 1e-9 for a, b in zip(plan.trajectories, plan.trajectories[1:]))


def test_objects_one_arm_alone_reaches_are_moved_one_after_another(planner):
    objects = {"red block": (0.45, 0.3), "green block": (0.5, 0.45)}  # both on the left arm's side
    plan = planner.plan(ACTION, _state(objects))
    assert plan.success, plan.solver_stats
    assert "unreachable" in plan.solver_stats["together"]
    assert {p.robot for p in plan.trajectories} == {"iiwa_left"} and _one_after_another(plan)


def test_a_planner_told_not_to_moves_one_arm_at_a_time():
    plan = planner_for("bimanual", planning_scene("bimanual"), together=False).plan(ACTION, _state(OBJECTS))
    assert plan.success, plan.solver_stats
    assert {p.robot for p in plan.trajectories} == {"iiwa_left", "iiwa_right"} and _one_after_another(plan)
