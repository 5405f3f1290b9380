"""Suction on the real stations: pick a block, carry it, place it; refuse a heavy one; the
iiwa hands hold through the same seal at their grasp frame."""
import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from station.builder import build_station
from station.scenario import parse_station_config

START, GOAL = (0.45, 0.0), (0.45, -0.2)


def _ik(station, robot, frame, q0, p_tip):
    plant = station.plant
    tip = plant.GetFrameByName(frame, plant.GetModelInstanceByName(robot))
    ik = InverseKinematics(plant)
    ik.AddPositionConstraint(tip, np.zeros(3), plant.world_frame(), p_tip - 5e-4, p_tip + 5e-4)
    ik.AddAngleBetweenVectorsConstraint(tip, [0, 0, 1], plant.world_frame(), [0, 0, -1], 0, 0.01)
    ur5 = plant.GetModelInstanceByName(robot)
    full = plant.GetPositions(plant.CreateDefaultContext())
    plant.SetPositionsInArray(ur5, q0, full)
    ik.prog().SetInitialGuess(ik.q(), full)
    # Only the arm moves: pin the free bodies at their defaults.
    idx = [int(j.position_start()) for j in (plant.get_joint(i) for i in plant.GetJointIndices(ur5))]
    others = [i for i in range(plant.num_positions()) if i not in idx]
    ik.prog().AddBoundingBoxConstraint(full[others], full[others], ik.q()[others])
    result = Solve(ik.prog())
    assert result.is_success()
    return plant.GetPositionsFromArray(ur5, result.GetSolution(ik.q()))


def _run_pick(mass=None, *, station_name="tabletop", robot="ur5", frame="suction_tip",
              start=START, goal=GOAL, depth=0.002):
    obj = {"name": "red block", "position": list(start)}
    if mass:
        obj["mass"] = mass
    scenario = parse_station_config({"station": station_name, "cameras": [], "objects": [obj]})
    station = build_station(scenario)
    tool = station.grippers[robot]
    top = 0.04 + 0.001 - depth  # block height + feet, minus how deep the tool point goes
    home = station.home(robot)
    waypoints = [(0.0, home, 0), (1.0, (*start, top + 0.06), 0), (1.6, (*start, top), 1),
                 (2.1, (*start, top), 1), (2.8, (*start, top + 0.15), 1),
                 (3.8, (*goal, top + 0.15), 1), (4.6, (*goal, top + 0.005), 1),
                 (4.9, (*goal, top + 0.005), 0), (5.4, (*goal, top + 0.1), 0)]
    qs, q = [], home
    for t, p, _ in waypoints:
        q = q if t == 0 else _ik(station, robot, frame, q, np.array(p))
        qs.append(q)
    times = [w[0] for w in waypoints]
    builder = DiagramBuilder()
    st = builder.AddSystem(station.diagram)
    arm = builder.AddSystem(TrajectorySource(PiecewisePolynomial.CubicShapePreserving(
        times, np.array(qs).T, zero_end_point_derivatives=True)))
    cmd = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        times, np.array([[w[2] for w in waypoints]], dtype=float))))
    builder.Connect(arm.get_output_port(), st.GetInputPort(f"{robot}.position"))
    builder.Connect(cmd.get_output_port(), st.GetInputPort(f"{tool}.command"))
    for other in station.robots:
        if other.name != robot:
            hold = builder.AddSystem(TrajectorySource(PiecewisePolynomial(station.home(other.name))))
            builder.Connect(hold.get_output_port(), st.GetInputPort(f"{other.name}.position"))
            off = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros(1))))
            builder.Connect(off.get_output_port(),
                            st.GetInputPort(f"{station.grippers[other.name]}.command"))
    sim = Simulator(builder.Build())
    ctx = sim.get_mutable_context()
    log = {}
    for t in (2.05, 3.3, 5.4):
        sim.AdvanceTo(t)
        log[t] = (station.object_pose(ctx, "red block").translation().copy(),
                  station.held_object(ctx, robot),
                  st.GetOutputPort(f"{tool}.grasped").Eval(st.GetMyContextFromRoot(ctx))[0])
    return log


def test_suction_picks_carries_and_places_a_block():
    log = _run_pick()
    p_sealed, held, grasped = log[2.05]
    assert held == "red block" and grasped == 1.0
    p_carry, held, _ = log[3.3]
    assert held == "red block" and p_carry[2] > 0.1  # lifted along the trajectory
    p_end, held, grasped = log[5.4]
    assert held is None and grasped == 0.0
    assert np.linalg.norm(p_end[:2] - np.array(GOAL)) < 0.01
    assert abs(p_end[2] - 0.021) < 0.003  # resting on the table, not dropped through it


def test_suction_cannot_lift_a_block_heavier_than_its_rating():
    log = _run_pick(mass=3.0)  # 29 N > 15 N rated
    p_sealed, held, _ = log[2.05]
    assert held == "red block"  # the cup seals on it...
    p_carry, held, _ = log[3.3]
    assert held is None and p_carry[2] < 0.03  # ...but it slips off and stays down
    assert np.linalg.norm(p_carry[:2] - np.array(START)) < 0.01


def test_iiwa_hand_holds_a_block_through_the_same_seal():
    # Grasp point (between the fingertips) at the block's middle, fingers either side.
    log = _run_pick(station_name="bimanual", robot="iiwa_left", frame="iiwa_grasp",
                    start=(0.45, 0.3), goal=(0.45, 0.15), depth=0.02)
    assert log[2.05][1] == "red block" and log[3.3][1] == "red block"
    assert log[3.3][0][2] > 0.1
    p_end, held, _ = log[5.4]
    assert held is None and np.linalg.norm(p_end[:2] - np.array((0.45, 0.15))) < 0.015
