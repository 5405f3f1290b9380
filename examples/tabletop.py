"""Tabletop (UR5 + suction): build the station from its scenario YAML, simulate it idle in
Meshcat, then compare what the camera perceives with the plant's ground truth.

Run: python examples/tabletop.py [--duration T] [--station-config CONFIG.yaml ...]
"""
import numpy as np
from _example import build, parse_args, run

from station.simulate import idle_diagram

args = parse_args("tabletop", __doc__)
station = build("tabletop", args, observation="perception")
simulator = run(station, idle_diagram(station), args)
ctx = station.diagram.GetMyContextFromRoot(simulator.get_context())
seen = station.diagram.GetOutputPort("observation").Eval(ctx)  # renders the camera now
for name, err in station.perception_error(simulator.get_context()).items():
    found = seen.find(name)
    where = np.round(found.suction_point, 3) if found else "not seen"
    print(f"{name:>12}: perception error {1000 * err:.1f} mm, suction point {where}")
