"""Bimanual (two iiwa 7): both arms at once. The executive plans "put the red block and the
green block in the bins" (each arm takes one block to its own bin, past a bottle standing
between them) and streams both arms' phases to their position ports at the same time.

Run: python examples/bimanual.py [--duration T] [--station-config CONFIG.yaml ...]
"""
from _example import build, parse_args, run
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from planners.actions import Action
from station.scenario import ObjectConfig
from knowno_drake.executive import connect_to_station, executive_for
from knowno_drake.planner_system import PlannedAction

OBJECTS = {"red block": (0.45, 0.3), "green block": (0.42, -0.32), "bottled water": (0.5, 0.0)}
ACTION = Action(("red block", "green block"), "bins")

args = parse_args("bimanual", __doc__, duration=6.0)
station = build("bimanual", args, cameras=[],
                objects=[ObjectConfig(name=n, position=xy) for n, xy in OBJECTS.items()])
builder = DiagramBuilder()
hw = builder.AddSystem(station.diagram)
executive = builder.AddSystem(executive_for(station))
action = builder.AddSystem(ConstantValueSource(AbstractValue.Make(PlannedAction(1, 0, ACTION, None, False))))
builder.Connect(action.get_output_port(), executive.GetInputPort("action"))
connect_to_station(builder, hw, executive, station)
simulator = run(station, builder.Build(), args)
state = executive.exec_state(executive.GetMyContextFromRoot(simulator.get_context()))
for log in state.plans:
    print(f"plan: {log.reason} for {log.robot} in {log.solve_time_s:.1f} s, {log.duration_s:.1f} s of motion")
print(f"execution: {state.status.state if state.status else 'not started'}"
      f"{' (' + state.status.reason + ')' if state.status and state.status.reason else ''}")
