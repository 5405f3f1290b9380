"""Straight end-effector segments (approach, lift, place, retreat) by chained IK."""
from __future__ import annotations

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from planners.motion.ik import EETarget, solve_ik
from planners.motion.scene import PlanningScene

EE_SPEED = 0.15  # m/s along straight segments
HOLD_TOL = 0.005  # rad the tool's orientation may drift along a straight segment
JOINT_SPEED_FRACTION = 0.5  # of each joint's velocity limit


def straight_segment(scene: PlanningScene, robot: str, q0: np.ndarray, p_to, *, steps: int = 4):
    """Joint trajectory (full positions, starting at t=0) moving the EE in a straight line
    from its pose at ``q0`` to ``p_to``, keeping its orientation; None when an intermediate IK fails. Its slow
    timing is only the path's parameterization: the planner retimes it with Toppra."""
    X = scene.ee_pose(robot, q0)
    p_from, rotation = X.translation(), tuple(X.rotation().matrix().ravel())
    p_to = np.asarray(p_to, dtype=float)
    qs = [q0]
    for a in np.linspace(0.0, 1.0, steps + 1)[1:]:
        q = solve_ik(scene, robot, EETarget(tuple(p_from + a * (p_to - p_from)), pos_tol=0.001, rotation=rotation,
                                           angle_tol=HOLD_TOL),
                     [qs[-1]], min_distance=None, limit_margin=0.0)
        if q is None:
            return None
        qs.append(q)
    Q = np.column_stack(qs)
    sl = scene.slice(robot)
    dq = np.abs(np.diff(Q[sl], axis=1))
    seg_time = np.maximum(np.linalg.norm(p_to - p_from) / steps / EE_SPEED,
                          (dq / (JOINT_SPEED_FRACTION * scene.velocity_limit[sl, None])).max(axis=0))
    # Cubic spline with zero end velocities peaks near 1.5x the mean speed: stretch for it.
    times = np.concatenate([[0.0], np.cumsum(1.5 * np.maximum(seg_time, 0.05))])
    zero = np.zeros(Q.shape[0])
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(times, Q, zero, zero)
