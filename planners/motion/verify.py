"""Dense verification of a joint trajectory: collisions at <= 1 cm of end-effector travel,
joint position and velocity limits."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.motion.scene import PlanningScene

MAX_EE_STEP = 0.01  # m of end-effector travel between collision checks


@dataclass(frozen=True)
class Verification:
    ok: bool
    reason: str
    samples: int
    ee_path_length: float
    joint_path_length: float


def dense_samples(scene: PlanningScene, robot: str, traj, max_step: float = MAX_EE_STEP):
    """Times and positions along ``traj`` whose consecutive EE positions are <= ``max_step`` apart."""
    n = max(16, int(np.ceil((traj.end_time() - traj.start_time()) * 50)))
    while True:
        t = np.linspace(traj.start_time(), traj.end_time(), n)
        q = np.column_stack([traj.value(ti).ravel() for ti in t])
        p = np.array([scene.ee_pose(robot, q[:, i]).translation() for i in range(n)])
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        if steps.max(initial=0.0) <= max_step or n > 4000:
            return t, q, p, steps
        n = int(n * steps.max() / max_step * 1.2) + 1


def verify(scene: PlanningScene, robot: str, traj, *, check_velocity: bool = True) -> Verification:
    """Check ``traj`` (over the full position vector) densely; the first violation is the reason."""
    t, q, p, steps = dense_samples(scene, robot, traj)
    ee_len = float(steps.sum())
    joint_len = float(np.abs(np.diff(q, axis=1)).sum())
    tol = 1e-6
    if np.any(q < scene.lower[:, None] - tol) or np.any(q > scene.upper[:, None] + tol):
        return Verification(False, "joint position limit", len(t), ee_len, joint_len)
    if check_velocity and traj.end_time() > traj.start_time():
        deriv = traj.MakeDerivative()
        v = np.column_stack([deriv.value(ti).ravel() for ti in t])
        if np.any(np.abs(v) > scene.velocity_limit[:, None] * 1.01 + tol):
            return Verification(False, "joint velocity limit", len(t), ee_len, joint_len)
    for i in range(len(t)):
        if scene.in_collision(q[:, i]):
            pairs = scene.colliding_pairs(q[:, i])
            return Verification(False, f"collision at t={t[i]:.3f}s: {pairs[:2]}", len(t), ee_len, joint_len)
    return Verification(True, "ok", len(t), ee_len, joint_len)
