"""Two arms at once: an action moving two objects with no arm named gives each arm one, and
the two picks run side by side (free moves as one 14-DoF motion, straight moves checked
together). The real bimanual station carries it out; a distractor between them stays put."""
from dataclasses import replace

import numpy as np
import pytest

from planners.actions import Action
from planners.motion.planner import _Failure, _Step, planner_for
from station.layout import planning_scene
from knowno_drake.episode import state_satisfies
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
    assert state_satisfies(final, entry)
    # Negative cases: a block left where it stood is not "in the bins"; either bin counts for each.
    left_out = {**final.objects, "green block": replace(final.objects["green block"], position=run.start["green block"])}
    assert not state_satisfies(replace(final, objects=left_out), entry)
    one_bin = {**final.objects, "green block": final.objects["red block"]}
    assert state_satisfies(replace(final, objects=one_bin), entry)
    assert run.moved("bottled water") < 0.01
