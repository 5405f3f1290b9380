"""Tabletop (UR5 + suction): build from a scenario, observe the table with the camera and
compare perception with the plant's ground truth.

Run: python examples/tabletop_station.py
"""
import numpy as np

from station.builder import build_station
from station.scenario import parse_scenario
from station.simulate import idle_diagram, simulate

scenario = parse_scenario({
    "station": "tabletop", "observation": "perception",
    "objects": [{"name": "blue block"}, {"name": "yellow block", "position": [0.5, -0.1]},
                {"name": "green bowl"}],
    "random_placement": {"seed": 3}})
station = build_station(scenario)
simulator, _ = simulate(station, idle_diagram(station), 0.3)
ctx = station.diagram.GetMyContextFromRoot(simulator.get_context())
seen = station.diagram.GetOutputPort("observation").Eval(ctx)  # from the camera
for name, err in station.perception_error(simulator.get_context()).items():
    print(f"{name:>12}: perception error {1000 * err:.1f} mm, suction point "
          f"{np.round(seen.find(name).suction_point, 3)}")
