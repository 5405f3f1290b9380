"""Bimanual (two iiwa 7): drive both arms' position ports with joint trajectories and record
the run in Meshcat.

Run: python examples/bimanual_station.py  (writes out/bimanual.html)
"""
import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from station.builder import build_station
from station.scenario import default_scenario
from station.simulate import simulate

station = build_station(default_scenario("bimanual"), meshcat=Meshcat())
builder = DiagramBuilder()
hw = builder.AddSystem(station.diagram)
for arm, sign in (("iiwa_left", 1.0), ("iiwa_right", -1.0)):
    home = station.home(arm)
    wave = home + sign * np.array([0.6, 0.2, 0, 0.3, 0, 0, 0])
    traj = PiecewisePolynomial.CubicShapePreserving(
        [0.0, 1.5, 3.0], np.column_stack([home, wave, home]), zero_end_point_derivatives=True)
    source = builder.AddSystem(TrajectorySource(traj))
    builder.Connect(source.get_output_port(), hw.GetInputPort(f"{arm}.position"))
for tool in station.grippers.values():
    off = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(off.get_output_port(), hw.GetInputPort(f"{tool}.command"))
simulator, result = simulate(station, builder.Build(), 3.0, html="out/bimanual.html")
state = hw.GetOutputPort("iiwa_left.state_estimated").Eval(
    station.diagram.GetMyContextFromRoot(simulator.get_context()))
print(f"left arm back home within {np.abs(state[:7] - station.home('iiwa_left')).max():.4f} rad; "
      f"realtime_factor={result.realtime_factor:.2f}; recording in out/bimanual.html")
