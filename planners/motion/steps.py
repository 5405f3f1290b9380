"""One motion of a plan and how it is planned: a :class:`Step` is a free ``move`` to an
:class:`EETarget`, a ``straight`` segment to a point or a ``settle`` (holding still), and
:class:`StepSolver` turns it into a retimed, densely verified :class:`Phase`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from planners.motion.ik import EETarget, seeds_toward, solve_ik
from planners.motion.results import Phase, PlanFailure, robot_rows
from planners.motion.scene import PlanningScene
from planners.motion.segments import straight_segment
from planners.motion.timing import NEAR_TABLE_EE_SPEED, retime
from planners.motion.trajopt import TrajOptOptions, default_vias, optimize_motion
from planners.motion.verify import verify

SETTLE_S = 0.4  # s held still over a bin or drawer before the drop


@dataclass(frozen=True)
class Step:
    """One motion a pick and place asks for: a free ``move`` to an :class:`EETarget`, a
    ``straight`` segment to a point or a ``settle`` (holding still), in ``scene``;
    ``near`` seeds a move's IK, ``ee_speed`` caps a move's end-effector speed."""

    kind: str
    name: str
    scene: PlanningScene
    robot: str
    goal: object = None
    gripper: bool = False
    near: np.ndarray | None = None
    ee_speed: float | None = None  # m/s: a move's end-effector speed limit (None: the joints' limits only)


class StepSolver:
    """Plans single steps of the robots of ``scene`` (free moves with ``opts``)."""

    def __init__(self, scene: PlanningScene, opts: TrajOptOptions):
        self.scene = scene
        self.opts = opts

    def solve(self, step: Step, q: np.ndarray, phases: list, stats) -> np.ndarray:
        """The motion ``step`` asks for, from ``q``, appended to ``phases``; the full
        configuration after it."""
        if step.kind == "move":
            return self._move(phases, step.name, step.scene, step.robot, q, step.goal, step.gripper, stats,
                              near=step.near, ee_speed=step.ee_speed)
        if step.kind == "straight":
            return self._straight(phases, step.name, step.scene, step.robot, q, step.goal, step.gripper)
        return self._settle(phases, step.name, step.scene, step.robot, q)

    def goal(self, name, scene, robot, q, target: EETarget, near) -> np.ndarray:
        """A collision-free configuration of ``robot`` at ``target`` (the others as in ``q``),
        its IK seeded by ``near`` first; ``blocked`` when only the objects prevent one."""
        def ik(s):
            seeds = ([near] if near is not None else []) + seeds_toward(self.scene, robot, q, target.position)
            return solve_ik(s, robot, target, seeds, min_distance=self.opts.margin)
        q_goal = ik(scene)
        if q_goal is None:
            blocked = scene.obstacles != self.scene.obstacles and ik(self.scene.with_held(*scene.held)) is not None
            raise PlanFailure("blocked" if blocked else "ik_infeasible",
                              f"{name}: no collision-free IK for {robot} at {np.round(target.position, 3)}"
                              + (" (objects in the way)" if blocked else ""))
        return q_goal

    def _move(self, phases, name, scene, robot, q, target: EETarget, gripper, stats, near=None,
              ee_speed=None) -> np.ndarray:
        """A free motion of ``robot`` from ``q`` to ``target`` (its IK seeded also by ``near``,
        a configuration close to the goal; its end effector no faster than ``ee_speed``)."""
        q_goal = self.goal(name, scene, robot, q, target, near)
        res = optimize_motion(scene, robot, q, target, q_goal_guess=q_goal,
                              via=lambda: default_vias(scene, robot, q, q_goal), opts=self.opts)
        stats["phases"].append({"phase": name, **res.stats})
        if not res.success:
            raise PlanFailure(res.reason, f"{name}: {res.stats}")
        return self._add(phases, name, scene, robot, res.trajectory, gripper, ee_speed=ee_speed)

    def _straight(self, phases, name, scene, robot, q, p, gripper) -> np.ndarray:
        path = straight_segment(scene, robot, q, p)
        if path is None:
            raise PlanFailure("ik_infeasible", f"{name}: straight segment of {robot} to {np.round(p, 3)} has no IK")
        return self._add(phases, name, scene, robot, path, gripper, ee_speed=NEAR_TABLE_EE_SPEED)

    def _settle(self, phases, name, scene, robot, q) -> np.ndarray:
        """Hold still, gripper on: before a drop, so that a swinging object is released where
        planned, or while the other hand takes hold of it."""
        hold = PiecewisePolynomial.ZeroOrderHold([0.0, SETTLE_S], np.column_stack([q, q]))
        phases.append(Phase(name, robot, robot_rows(hold, self.scene.slice(robot)), True, scene.held_by(robot)))
        return q

    def _add(self, phases, name, scene, robot, path, gripper, ee_speed=None) -> np.ndarray:
        """Retime ``path``, verify the timed trajectory densely and append it as a phase."""
        traj = retime(scene, path, robot=robot, ee_speed=ee_speed)
        check = verify(scene, robot, traj)
        if not check.ok:
            raise PlanFailure("verification_failed", f"{name}: {check.reason}")
        phases.append(Phase(name, robot, robot_rows(traj, self.scene.slice(robot)), gripper, scene.held_by(robot),
                            check.ee_path_length))
        return traj.value(traj.end_time()).ravel()
