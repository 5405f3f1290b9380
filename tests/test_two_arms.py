"""Two arms at once: an action moving two objects with no arm named gives each arm one, and
the two picks run side by side (free moves as one 14-DoF motion, straight moves checked
together). The real bimanual station carries it out; a distractor between them stays put."""
from dataclasses import replace

import numpy as np
import pytest

from planners.actions import Action
from planners.motion.ik import EETarget
from planners.motion.planner import MotionState, _Failure, _Step, planner_for
from station.layout import planning_scene
from station.objects import get_object
from knowno_drake.episode import state_satisfies
from knowno_drake.execute import snapshot
from knowno_drake.executive import object_sizes
from tests.test_motion_clutter import run_action

OBJECTS = {"red block": (0.45, 0.3), "green block": (0.42, -0.32), "bottled water": (0.5, 0.0)}
ACTION = Action(("red block", "green block"), "bins")


def _state(objects) -> MotionState:
    return MotionState({}, {n: (*xy, get_object(n).rest_z) for n, xy in objects.items()}, object_sizes(objects))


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

    station, state, ctx, start = run_action("bimanual", OBJECTS, ACTION)
    assert state.status.state == "done", state.status.reason
    assert ctx.get_time() < one_by_one  # done in less simulated time than the phases one by one take
    final = snapshot(station, ctx, "all steps done")
    entry = {"object": list(ACTION.objects), "target": ACTION.target}
    assert state_satisfies(final, entry)
    # Negative cases: a block left where it stood, or both in the same bin, is not "in the bins".
    left_out = {**final.objects, "green block": replace(final.objects["green block"], position=tuple(start["green block"]))}
    assert not state_satisfies(replace(final, objects=left_out), entry)
    one_bin = {**final.objects, "green block": final.objects["red block"]}
    assert state_satisfies(replace(final, objects=one_bin), entry)  # either bin counts for each
    moved = np.linalg.norm(station.object_pose(ctx, "bottled water").translation() - start["bottled water"])
    assert moved < 0.01


@pytest.mark.parametrize("gap, ok", [(0.04, False), (0.3, True)])
def test_straight_moves_taken_together_are_verified_together(planner, gap, ok):
    """Each arm's straight reach is free on its own; 4 cm apart the two hands collide."""
    scene, q = planner.scene, planner.scene.full_q({})
    steps = [_Step("straight", "reach", scene, "iiwa_left", np.array([0.55, gap / 2, 0.25])),
             _Step("straight", "reach", scene, "iiwa_right", np.array([0.55, -gap / 2, 0.25]))]
    for step in steps:
        planner._stage([step], q, {"phases": []})
    if ok:
        stage, _ = planner._stage(steps, q, {"phases": []})
        assert [p.start for p in stage] == [0.0, 0.0]
    else:
        with pytest.raises(_Failure, match="together: collision .*iiwa_left.*iiwa_right"):
            planner._stage(steps, q, {"phases": []})


def test_objects_one_arm_alone_reaches_are_moved_one_after_another(planner):
    objects = {"red block": (0.45, 0.3), "green block": (0.5, 0.45)}  # both on the left arm's side
    plan = planner.plan(ACTION, _state(objects))
    assert plan.success, plan.solver_stats
    assert "unreachable" in plan.solver_stats["together"]
    assert {p.robot for p in plan.trajectories} == {"iiwa_left"}
    assert all(a.end <= b.start + 1e-9 for a, b in zip(plan.trajectories, plan.trajectories[1:]))
