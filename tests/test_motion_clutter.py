"""Every object is an obstacle: on each station a tall distractor stands where the straight
joint-space transfer would carry the object through it. The real station (physics, suction)
runs the executive's plan: the task succeeds and the distractor moves less than 1 cm. A tall
bottle, held by its top, is carried slowly enough to stay on the cup, and a carried can
passes clear over a can of its height."""
import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from planners.actions import Action
from planners.motion.verify import verify
from station.scenario import parse_station_config
from conftest import judge
from knowno_drake.execute import run_actions
from knowno_drake.executive import object_sizes
from planners.motion.planner import planner_for
from planners.motion.state import MotionState
from station.objects import get_object
from station.layout import planning_scene

CASES = {
    "tabletop": ({"red block": (0.35, -0.2), "bottled water": (0.52, 0.03)}, Action(("red block",), "blue plate")),
    "kitchen": ({"Coke": (0.38, 0.05), "bottled water": (0.40, -0.2)}, Action(("Coke",), "recycling bin")),
    "bimanual": ({"red block": (0.5, 0.0), "bottled water": (0.6, 0.4)}, Action(("red block",), "left bin", "left")),
}
DISTRACTOR = "bottled water"


def run_action(station_name: str, objects: dict, action: Action, **planner):
    """The real station (objects at the given xy) carrying out ``action``: a :class:`Run`."""
    config = parse_station_config({"station": station_name, "cameras": [],
                             "objects": [{"name": n, "position": list(xy)} for n, xy in objects.items()]})
    return run_actions(config, [action], planner=planner_for(station_name, planning_scene(station_name), **planner))


def _state(objects) -> MotionState:
    return MotionState({}, {n: (*xy, get_object(n).rest_z) for n, xy in objects.items()}, object_sizes(objects))


@pytest.mark.parametrize("station_name", sorted(CASES))
def test_distractor_in_the_straight_path_is_avoided(station_name):
    objects, action = CASES[station_name]
    # The control: the straight joint-space transfer between the plan's ends hits the distractor.
    planner = planner_for(station_name, planning_scene(station_name))
    plan = planner.plan(action, _state(objects))
    assert plan.success, plan.solver_stats
    i = [p.name for p in plan.trajectories].index("transfer")
    transfer = plan.trajectories[i]
    scene = planner.scene.with_obstacles(_state(objects).boxes(exclude=action.objects)).with_held(transfer.held)
    ends = [planner.scene.full_q({transfer.robot: transfer.trajectory.value(t).ravel()})
            for t in (0.0, transfer.trajectory.end_time())]
    straight = verify(scene, transfer.robot, PiecewisePolynomial.FirstOrderHold([0, 1], np.column_stack(ends)))
    assert not straight.ok and DISTRACTOR in straight.reason
    run = run_action(station_name, objects, action)
    assert run.finish == "all steps done", run.finish
    assert judge.state_satisfies(run.final_state(), {"object": action.objects[0], "target": action.target})
    assert run.moved(DISTRACTOR) < 0.01, f"the distractor moved {run.moved(DISTRACTOR):.3f} m"


def test_a_tall_bottle_carried_by_its_top_stays_on_the_cup():
    """At full speed the start of the transfer swung this 0.5 kg, 21 cm bottle 1 cm off the
    UR5's seal and it fell; carried at NEAR_TABLE_EE_SPEED it reaches the pick-up held."""
    objects = {"Coke": (0.29, -0.06), "bottled tea": (0.261, -0.245), "orange": (0.419, -0.085),
               "apple": (0.255, 0.053), "energy bar": (0.396, 0.097)}
    action = Action(("bottled tea",), "pick-up")
    run = run_action("kitchen", objects, action)
    assert run.finish == "all steps done", run.finish
    assert judge.state_satisfies(run.final_state(), action.to_entry())


def test_a_carried_can_passes_clear_over_a_can_of_its_height():
    """The Sprite carried next to the apple passes over the Pepsi: planned with the held
    can 5 mm shorter (HELD_SHRINK) its bottom scraped the Pepsi's top and pushed it 3.4 cm;
    planned at its full size plus CARRY_MARGIN it clears it."""
    objects = {"apple": (0.294, 0.088, -0.829), "orange": (0.26, -0.016, -0.556), "Sprite": (0.386, -0.094, 3.061),
               "Pepsi": (0.416, 0.096, 0.896), "rice chips": (0.274, -0.217, 3.028)}
    config = parse_station_config({"station": "kitchen", "cameras": [], "objects": [
        {"name": n, "position": [x, y], "yaw": yaw} for n, (x, y, yaw) in objects.items()]})
    action = Action(("Sprite",), "next to apple")
    run = run_actions(config, [action], planner=planner_for("kitchen", planning_scene("kitchen")))
    assert run.finish == "all steps done", run.finish
    assert run.moved("Pepsi") < 0.01, f"the Pepsi moved {run.moved('Pepsi'):.3f} m"
