"""Concurrent two-arm motions (planners.motion.dual): frozen 14-DoF problems (benchmarks/
motion.py --freeze-dual: handover, twopicks; none straight-line feasible) plan, pass dense
verification over both arms and stay within the recorded bounds; an arm-to-arm hand-over
ends with the tools facing; impossible requests fail with a reason; bad input is an InputError."""
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from calibration.errors import InputError
from planners.motion.dual import plan_dual, plan_handover, verify_robots
from planners.motion.geometry import Box
from planners.motion.ik import EETarget, solve_ik
from planners.motion.scene import HeldObject
from planners.motion.trajopt import TrajOptOptions
from planners.motion.verify import dense_samples
from station.layout import planning_scene

DATA = json.loads((Path(__file__).parent / "data" / "motion" / "dual_problems.json").read_text())
FAMILIES = ("handover", "twopicks")
PER_FAMILY = 4  # of the frozen problems replayed here (runtime); all are counted
PROBLEMS = [p for f in FAMILIES for p in [q for q in DATA["problems"] if q["family"] == f][:PER_FAMILY]]
BOTH = ("iiwa_left", "iiwa_right")
CLEARANCE = TrajOptOptions().clearance


@pytest.fixture(scope="module")
def scene():
    return planning_scene("bimanual")


def test_every_family_has_enough_problems():
    counts = Counter(p["family"] for p in DATA["problems"])
    assert all(counts[f] >= 10 for f in FAMILIES), counts


def _problem_scene(scene, problem):
    s = scene.with_obstacles(tuple(Box(b["name"], tuple(b["size"]), tuple(b["center"]), b["yaw"])
                                   for b in problem["boxes"]))
    held = problem.get("held")
    return s.with_held(HeldObject(held["robot"], tuple(held["size"]), held["offset"]) if held else None)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p["id"] for p in PROBLEMS])
def test_frozen_problem(scene, problem):
    s = _problem_scene(scene, problem)
    q0, q1 = np.array(problem["q0"]), np.array(problem["q1"])
    # The problem needs planning: the straight 14-DoF segment collides.
    segment = PiecewisePolynomial.FirstOrderHold([0, 1], np.column_stack([q0, q1]))
    assert any(s.in_collision(q) for r in BOTH for q in dense_samples(s, r, segment)[1].T)
    res = plan_dual(s, q0, {r: q1[s.slice(r)] for r in BOTH})
    assert res.success and res.reason == "ok", res.stats
    check = verify_robots(s, BOTH, res.trajectory)
    assert check.ok, check.reason
    # Clear of everything, not touching: 5 mm at every dense sample (both ends have 1 cm).
    assert min(s.min_distance(q) for r in BOTH for q in dense_samples(s, r, res.trajectory)[1].T) >= CLEARANCE
    assert np.allclose(res.trajectory.value(res.trajectory.end_time()).ravel(), q1, atol=1e-6)
    assert check.ee_path_length <= problem["bounds"]["path_len"]
    assert res.duration <= problem["bounds"]["duration_s"]


def test_arm_to_arm_handover_meets_tool_to_tool(scene):
    point = np.array([0.5, 0.0, 0.3])
    res = plan_handover(scene, "iiwa_left", "iiwa_right", scene.full_q({}), (0.05, 0.05, 0.08), point)
    assert res.success, res.stats
    q1 = res.trajectory.value(res.trajectory.end_time()).ravel()
    giver, receiver = scene.ee_pose("iiwa_left", q1), scene.ee_pose("iiwa_right", q1)
    assert np.linalg.norm(giver.translation() - point) <= 0.01
    # Tools face each other across the object, along the line between the arms' bases.
    z_g, z_r = giver.rotation().matrix()[:, 2], receiver.rotation().matrix()[:, 2]
    assert z_g @ z_r < -0.98 and z_g[1] < -0.98
    assert 0.08 < np.linalg.norm(receiver.translation() - giver.translation()) < 0.15
    held = scene.with_held(HeldObject("iiwa_left", (0.05, 0.05, 0.08)))
    assert verify_robots(held, BOTH, res.trajectory).ok


def test_two_picks_at_once(scene):
    goals = {"iiwa_left": EETarget((0.5, 0.1, 0.12)), "iiwa_right": EETarget((0.5, -0.1, 0.12))}
    res = plan_dual(scene, scene.full_q({}), goals)
    assert res.success, res.stats
    q1 = res.trajectory.value(res.trajectory.end_time()).ravel()
    for robot, goal in goals.items():
        assert np.linalg.norm(scene.ee_pose(robot, q1).translation() - goal.position) <= 0.005


def test_goal_inside_an_obstacle_fails_with_a_reason(scene):
    s = scene.with_obstacles((Box("block", (0.2, 0.2, 0.3), (0.5, 0.2, 0.15)),))
    res = plan_dual(s, s.full_q({}), {"iiwa_left": EETarget((0.5, 0.2, 0.12)),
                                      "iiwa_right": EETarget((0.5, -0.2, 0.12))})
    assert not res.success and res.reason == "ik_infeasible" and res.trajectory is None


def test_crossing_arms_fail_with_a_reason(scene):
    # Each arm's goal alone is collision-free; together the two hands occupy the same spot.
    q0 = scene.full_q({})
    goal = {r: solve_ik(scene, r, EETarget((0.5, 0.0, 0.15)), [q0])[scene.slice(r)] for r in BOTH}
    res = plan_dual(scene, q0, goal)
    assert not res.success and res.reason == "blocked" and res.trajectory is None


def test_unreachable_handover_point(scene):
    res = plan_handover(scene, "iiwa_left", "iiwa_right", scene.full_q({}), (0.05, 0.05, 0.08), (1.6, 0.0, 0.3))
    assert not res.success and res.reason == "unreachable"


BAD = [
    ("unknown robot", lambda s, q: plan_handover(s, "iiwa_left", "ur5", q, (0.05,) * 3, (0.5, 0, 0.3))),
    ("same robot twice", lambda s, q: plan_handover(s, "iiwa_left", "iiwa_left", q, (0.05,) * 3, (0.5, 0, 0.3))),
    ("NaN point", lambda s, q: plan_handover(s, "iiwa_left", "iiwa_right", q, (0.05,) * 3, (0.5, math.nan, 0.3))),
    ("short point", lambda s, q: plan_handover(s, "iiwa_left", "iiwa_right", q, (0.05,) * 3, (0.5, 0.0))),
    ("negative size", lambda s, q: plan_handover(s, "iiwa_left", "iiwa_right", q, (0.05, -1, 0.05), (0.5, 0, 0.3))),
    ("short q0", lambda s, q: plan_dual(s, q[:7], {"iiwa_left": EETarget((0.5, 0.1, 0.12))})),
    ("NaN q0", lambda s, q: plan_dual(s, np.full(14, np.nan), {"iiwa_left": EETarget((0.5, 0.1, 0.12))})),
    ("unknown robot goal", lambda s, q: plan_dual(s, q, {"ur5": EETarget((0.5, 0.1, 0.12))})),
    ("NaN target", lambda s, q: plan_dual(s, q, {"iiwa_left": EETarget((0.5, math.inf, 0.12))})),
    ("wrong-size joint goal", lambda s, q: plan_dual(s, q, {"iiwa_left": np.zeros(6)})),
    ("NaN joint goal", lambda s, q: plan_dual(s, q, {"iiwa_left": np.full(7, np.nan)})),
]


@pytest.mark.parametrize("call", [c for _, c in BAD], ids=[n for n, _ in BAD])
def test_bad_input_is_an_input_error(scene, call):
    with pytest.raises(InputError):
        call(scene, scene.full_q({}))
