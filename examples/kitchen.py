"""Kitchen (UR5 at the counter): build the station from its scenario YAML (or a config such
as examples/kitchen_scenario.yaml), simulate it idle in Meshcat and print what the planner
would observe.

Run: python examples/kitchen.py [--duration T] [--station-config examples/kitchen_scenario.yaml]
"""
from _example import build, parse_args, run

from station.simulate import idle_diagram

args = parse_args("kitchen", __doc__)
station = build("kitchen", args)
simulator = run(station, idle_diagram(station), args)
ctx = station.diagram.GetMyContextFromRoot(simulator.get_context())
observation = station.diagram.GetOutputPort("observation").Eval(ctx)
for obj in observation.objects:
    print(f"{obj.name:>14} at {tuple(round(c, 3) for c in obj.position)}")
print(f"places: {', '.join(observation.places)}")
