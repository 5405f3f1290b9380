"""Kitchen (UR5 at the counter): load a scenario file (or the default), build, simulate idle,
write the Meshcat recording and print what the planner would observe.

Run: python examples/kitchen_station.py [SCENARIO.yaml]  (writes out/kitchen.html)
"""
import sys

from pydrake.geometry import Meshcat

from station.builder import build_station
from station.scenario import default_scenario, load_scenario
from station.simulate import idle_diagram, simulate

scenario = load_scenario(sys.argv[1]) if len(sys.argv) > 1 else default_scenario("kitchen")
station = build_station(scenario, meshcat=Meshcat())
simulator, result = simulate(station, idle_diagram(station), 2.0, html="out/kitchen.html")
ctx = station.diagram.GetMyContextFromRoot(simulator.get_context())
observation = station.diagram.GetOutputPort("observation").Eval(ctx)
for obj in observation.objects:
    print(f"{obj.name:>14} at {tuple(round(c, 3) for c in obj.position)}")
print(f"places: {', '.join(observation.places)}")
print(f"realtime_factor={result.realtime_factor:.2f}; recording in out/kitchen.html")
