"""Every object is an obstacle: on each station a tall distractor stands where the straight
joint-space transfer would carry the object through it. The real station (physics, suction)
runs the executive's plan: the task succeeds and the distractor moves less than 1 cm."""
import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource
from pydrake.trajectories import PiecewisePolynomial

from planners.actions import Action
from planners.motion.verify import verify
from station.builder import build_station
from station.scenario import parse_scenario
from knowno_drake.executive import Executive, Robot, connect_to_station, object_sizes
from knowno_drake.planner_system import PlannedAction
from knowno_drake.episode import state_satisfies
from knowno_drake.execute import snapshot
from planners.motion.planner import MotionState, planner_for
from station.objects import get_object
from station.layout import planning_scene

CASES = {
    "tabletop": ({"red block": (0.35, -0.2), "bottled water": (0.52, 0.03)}, Action(("red block",), "blue plate")),
    "kitchen": ({"Coke": (0.38, 0.05), "bottled water": (0.40, -0.2)}, Action(("Coke",), "recycling bin")),
    "bimanual": ({"red block": (0.5, 0.0), "bottled water": (0.6, 0.4)}, Action(("red block",), "left bin", "left")),
}
DISTRACTOR = "bottled water"


def run_action(station_name: str, objects: dict, action: Action, limit_s: float = 15.0):
    """Simulate the executive carrying out ``action`` in the real station; the station, the
    executive, its final status and the root context."""
    station = build_station(parse_scenario({"station": station_name, "cameras": [],
                                            "objects": [{"name": n, "position": list(xy)} for n, xy in objects.items()]}))
    b = DiagramBuilder()
    sd = b.AddSystem(station.diagram)
    ex = b.AddSystem(Executive(planner_for(station_name, planning_scene(station_name)),
                               [Robot(r.name, r.home, station.grippers[r.name]) for r in station.robots],
                               object_sizes(objects)))
    src = b.AddSystem(ConstantValueSource(AbstractValue.Make(PlannedAction(1, 0, action, "A", False))))
    b.Connect(src.get_output_port(), ex.GetInputPort("action"))
    connect_to_station(b, sd, ex, station)
    sim = Simulator(b.Build())
    ctx = sim.get_mutable_context()
    ec = ex.GetMyContextFromRoot(ctx)
    start = {n: station.object_pose(ctx, n).translation().copy() for n in objects}
    sim.AdvanceTo(0.05)
    while ctx.get_time() < limit_s and ex.exec_state(ec).status.state == "running":
        sim.AdvanceTo(ctx.get_time() + 0.5)
    return station, ex.exec_state(ec), ctx, start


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
    station, state, ctx, start = run_action(station_name, objects, action)
    assert state.status.state == "done", state.status.reason
    assert state_satisfies(snapshot(station, ctx, "all steps done"), {"object": action.objects[0], "target": action.target})
    moved = np.linalg.norm(station.object_pose(ctx, DISTRACTOR).translation() - start[DISTRACTOR])
    assert moved < 0.01, f"the distractor moved {moved:.3f} m"
