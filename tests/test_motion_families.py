"""Frozen benchmark problems (benchmarks/motion.py --freeze: clutter, bins, shelf; none is
straight-line feasible): SQP solves each, the motion passes dense verification and keeps
5 mm from everything, and its path length and Toppra duration stay within the recorded
bounds."""
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from planners.motion.geometry import Box
from planners.motion.timing import retime
from planners.motion.trajopt import TrajOptOptions, default_vias, optimize_motion
from planners.motion.verify import dense_samples, verify
from station.layout import planning_scene

DATA = json.loads((Path(__file__).parent / "data" / "motion" / "problems.json").read_text())
PER_FAMILY = 10
PROBLEMS = [p for f in ("clutter", "bins", "shelf") for p in [q for q in DATA["problems"] if q["family"] == f][:PER_FAMILY]]
ROBOT = "iiwa_left"


@pytest.fixture(scope="module")
def scene():
    return planning_scene("bimanual")


def test_every_family_has_enough_problems():
    assert Counter(p["family"] for p in PROBLEMS) == {"clutter": PER_FAMILY, "bins": PER_FAMILY, "shelf": PER_FAMILY}


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p["id"] for p in PROBLEMS])
def test_frozen_problem(scene, problem):
    s = scene.with_obstacles(tuple(Box(b["name"], tuple(b["size"]), tuple(b["center"]), b["yaw"])
                                   for b in problem["boxes"]))
    q0, q1 = s.full_q({ROBOT: problem["q0"]}), s.full_q({ROBOT: problem["q1"]})
    # The problem needs planning: the straight segment collides.
    _, q, _ = dense_samples(s, ROBOT, PiecewisePolynomial.FirstOrderHold([0, 1], np.column_stack([q0, q1])))
    assert any(s.in_collision(q[:, i]) for i in range(q.shape[1]))
    res = optimize_motion(s, ROBOT, q0, q1, q_goal_guess=q1, via=lambda: default_vias(s, ROBOT, q0, q1))
    assert res.success, res.stats
    timed = retime(s, res.trajectory)
    check = verify(s, ROBOT, timed)
    assert check.ok, check.reason
    # Clear of everything, not touching: 5 mm at every dense sample (both ends have 1 cm).
    assert min(s.min_distance(q) for q in dense_samples(s, ROBOT, timed)[1].T) >= TrajOptOptions().clearance
    assert np.allclose(timed.value(timed.end_time()).ravel(), q1, atol=1e-6)
    assert check.ee_path_length <= problem["bounds"]["path_len"]
    assert timed.end_time() <= problem["bounds"]["duration_s"]
