"""Bimanual (two iiwa 7): build the station from its scenario YAML and drive both arms'
position ports with joint trajectories in Meshcat.

Run: python examples/bimanual.py [--duration T] [--scenario CONFIG.yaml ...]
"""
import numpy as np
from _example import build, parse_args, run
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

args = parse_args("bimanual", __doc__)
station = build("bimanual", args, cameras=[])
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
simulator = run(station, builder.Build(), args)
state = hw.GetOutputPort("iiwa_left.state_estimated").Eval(
    station.diagram.GetMyContextFromRoot(simulator.get_context()))
print(f"left arm {np.abs(state[:7] - station.home('iiwa_left')).max():.4f} rad from home "
      f"at t = {args.duration:g} s")
