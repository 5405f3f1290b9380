"""Inverse kinematics for one robot of a :class:`PlanningScene` (others held fixed)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import SnoptSolver

from planners.motion.scene import PlanningScene

_SOLVER = SnoptSolver()
FINGER_TOL = 0.02  # rad: how closely the hand's closing axis follows EETarget.finger_axis


@dataclass(frozen=True)
class EETarget:
    """End-effector goal: frame origin at ``position`` (world, m) within ``pos_tol``, and its
    orientation: exactly ``rotation`` (a 3x3 world rotation, row-major) when given; else,
    with ``tool_down``, the EE z axis along world ``axis`` (default -z, top-down), with
    ``upright`` the EE x axis along world -z (a side grasp: the tool horizontal, a held
    object upright), and with ``finger_axis`` (a world direction) the EE y axis, along
    which a hand closes, there. The z and x axes hold within ``angle_tol`` rad, the
    fingers within FINGER_TOL."""

    position: tuple[float, float, float]
    tool_down: bool = True
    pos_tol: float = 0.002
    angle_tol: float = 0.03
    axis: tuple[float, float, float] = (0.0, 0.0, -1.0)
    finger_axis: tuple[float, float, float] | None = None
    upright: bool = False
    rotation: tuple[float, ...] | None = None


def robot_bounds(scene: PlanningScene, robot: str | tuple[str, ...], q_fixed: np.ndarray, margin: float = 0.0):
    """Bounds on the full position vector: the joint limits of ``robot`` (a name or several)
    shrunk by ``margin`` rad, every other robot pinned at ``q_fixed``."""
    lo, hi = q_fixed.copy(), q_fixed.copy()
    for name in (robot,) if isinstance(robot, str) else robot:
        sl = scene.slice(name)
        lo[sl] = scene.lower[sl] + margin
        hi[sl] = scene.upper[sl] - margin
    return lo, hi


def add_ee_constraints(scene: PlanningScene, robot: str, target: EETarget, plant_context, add):
    """Add the position and orientation constraints of ``target``; ``add(constraint)`` binds them."""
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import (AngleBetweenVectorsConstraint, OrientationConstraint,
                                                      PositionConstraint)

    plant, frame = scene.plant, scene.ee_frame(robot)
    p = np.asarray(target.position, dtype=float)
    add(PositionConstraint(plant, plant.world_frame(), p - target.pos_tol, p + target.pos_tol, frame,
                           np.zeros(3), plant_context))

    def along(world_dir, ee_axis, tol):
        add(AngleBetweenVectorsConstraint(plant, plant.world_frame(), np.asarray(world_dir, dtype=float), frame,
                                          np.asarray(ee_axis, dtype=float), 0.0, tol, plant_context))
    if target.rotation is not None:
        R = RotationMatrix(np.asarray(target.rotation, dtype=float).reshape(3, 3))
        add(OrientationConstraint(plant, plant.world_frame(), R, frame, RotationMatrix(), target.angle_tol,
                                  plant_context))
        return
    if target.tool_down:
        along(target.axis, (0.0, 0.0, 1.0), target.angle_tol)
    if target.upright:
        along((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), target.angle_tol)
    if target.finger_axis is not None:
        along(target.finger_axis, (0.0, 1.0, 0.0), FINGER_TOL)


def solve_ik(scene: PlanningScene, robot: str, target: EETarget, seeds: list[np.ndarray], *,
             min_distance: float | None = 0.01, limit_margin: float = 0.05) -> np.ndarray | None:
    """Full position vector reaching ``target`` with ``robot`` (others as in ``seeds[0]``),
    closest to the first seed that converges; None when no seed gives a feasible solution.

    ``limit_margin`` keeps joints that far (rad) inside their limits; ``min_distance`` is the
    clearance kept from every obstacle (None: collisions ignored).
    """
    lo, hi = robot_bounds(scene, robot, seeds[0], limit_margin)
    for seed in seeds:
        ik = InverseKinematics(scene.plant, scene.plant_context, with_joint_limits=False)
        q, prog = ik.q(), ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(lo, hi, q)
        add_ee_constraints(scene, robot, target, scene.plant_context, lambda c: prog.AddConstraint(c, q))
        if min_distance is not None:
            ik.AddMinimumDistanceLowerBoundConstraint(min_distance, 0.02)
        start = np.clip(seed, lo, hi)
        prog.AddQuadraticErrorCost(np.eye(len(start)), start, q)
        prog.SetInitialGuess(q, start)
        result = _SOLVER.Solve(prog)
        if result.is_success():
            return np.clip(result.GetSolution(q), lo, hi)
    return None


def seeds_toward(scene: PlanningScene, robot: str, q: np.ndarray, p) -> list[np.ndarray]:
    """IK seeds for ``robot`` reaching ``p``: the configuration ``q``, then ``q`` with the robot
    at home turned toward ``p`` (joint 1 / shoulder pan)."""
    mount = scene.robot(robot)
    sl = scene.slice(robot)
    home = q.copy()
    home[sl] = mount.home
    base = np.asarray(mount.base_xyz)
    home[sl.start] = np.arctan2(p[1] - base[1], p[0] - base[0]) - mount.base_yaw
    return [q, home]
