"""Dense verification of a joint trajectory: collisions (or a clearance) at <= 1 cm of
end-effector travel, joint position and velocity limits."""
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


def _embed(scene: PlanningScene, robot: str, traj, q_fixed):
    """Evaluate ``traj`` as full position vectors (a robot-rows trajectory fills ``q_fixed``)."""
    n = scene.plant.num_positions()
    if traj.rows() == n:
        return lambda t: traj.value(t).ravel()
    sl = scene.slice(robot)

    def full(t):
        q = np.array(q_fixed, dtype=float)
        q[sl] = traj.value(t).ravel()
        return q
    return full


def dense_samples(scene: PlanningScene, robot: str, traj, q_fixed=None, max_step: float = MAX_EE_STEP):
    """Times and full positions along ``traj`` whose consecutive EE positions are <= ``max_step`` apart."""
    value = _embed(scene, robot, traj, q_fixed)
    n = max(16, int(np.ceil((traj.end_time() - traj.start_time()) * 50)))
    while True:
        t = np.linspace(traj.start_time(), traj.end_time(), n)
        q = np.column_stack([value(ti) for ti in t])
        p = np.array([scene.ee_pose(robot, q[:, i]).translation() for i in range(n)])
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        if steps.max(initial=0.0) <= max_step or n > 4000:
            return t, q, steps
        n = int(n * steps.max() / max_step * 1.2) + 1


def verify(scene: PlanningScene, robot: str, traj, q_fixed=None, clearance: float = 0.0) -> Verification:
    """Check ``traj`` densely (over the full position vector, or over ``robot``'s joints with
    the others at ``q_fixed``); the first violation is the reason. With ``clearance`` (m)
    every sample keeps that signed distance from everything, or as much as the closer of
    its two ends has (a motion cannot be clearer than where it starts or stops)."""
    t, q, steps = dense_samples(scene, robot, traj, q_fixed)
    ee_len = float(steps.sum())
    joint_len = float(np.abs(np.diff(q, axis=1)).sum())
    tol = 1e-6
    if np.any(q < scene.lower[:, None] - tol) or np.any(q > scene.upper[:, None] + tol):
        return Verification(False, "joint position limit", len(t), ee_len, joint_len)
    if traj.end_time() > traj.start_time():
        deriv = traj.MakeDerivative()
        v = np.column_stack([deriv.value(ti).ravel() for ti in t])
        vmax = scene.velocity_limit if traj.rows() == len(scene.velocity_limit) else \
            scene.velocity_limit[scene.slice(robot)]
        if np.any(np.abs(v) > vmax[:, None] * 1.01 + tol):
            return Verification(False, "joint velocity limit", len(t), ee_len, joint_len)
    if clearance > 0.0:
        need = min(clearance, *(scene.min_distance(q[:, i], clearance) for i in (0, -1)))
        for i in range(len(t)):
            if (d := scene.min_distance(q[:, i], clearance)) < need:
                return Verification(False, f"clearance {d:.4f} m < {need:.4f} m at t={t[i]:.3f}s", len(t),
                                    ee_len, joint_len)
        return Verification(True, "ok", len(t), ee_len, joint_len)
    for i in range(len(t)):
        if scene.in_collision(q[:, i]):
            pairs = scene.colliding_pairs(q[:, i])
            return Verification(False, f"collision at t={t[i]:.3f}s: {pairs[:2]}", len(t), ee_len, joint_len)
    return Verification(True, "ok", len(t), ee_len, joint_len)


def verify_plan(scene: PlanningScene, phases, q_start: np.ndarray) -> list[Verification]:
    """Re-verify every phase of a one-arm-at-a-time plan from the full start configuration
    ``q_start``, each against the scene with that phase's held object."""
    q = np.array(q_start, dtype=float)
    out = []
    for ph in phases:
        out.append(verify(scene.with_held(ph.held), ph.robot, ph.trajectory, q))
        q[scene.slice(ph.robot)] = ph.trajectory.value(ph.trajectory.end_time()).ravel()
    return out
