"""What a plan is: a list of :class:`Phase` (one robot's timed joint trajectory and its
gripper command) in a :class:`PlanResult`, or why there is none. Every planning step raises
:class:`PlanFailure` with one of ``REASONS``; the planner turns it into a failed result."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import BsplineTrajectory

from planners.motion.scene import HeldObject, PlanningScene

REASONS = ("ok", "unreachable", "ik_infeasible", "not_converged", "verification_failed", "blocked")


@dataclass
class Phase:
    """One segment of a plan: ``trajectory`` over ``robot``'s joints (time starts at 0);
    ``gripper`` is the grasp (iiwa) or suction (UR5) command held during the phase."""

    name: str
    robot: str
    trajectory: object
    gripper: bool
    held: HeldObject | None = None
    ee_path_length: float = 0.0
    start: float = 0.0  # s from the plan's start (another robot's phase may run meanwhile)

    @property
    def end(self) -> float:
        return self.start + self.trajectory.end_time()


@dataclass
class PlanResult:
    success: bool
    reason: str
    trajectories: list[Phase]
    solve_time_s: float
    solver_stats: dict
    robot: str | None = None

    @property
    def duration(self) -> float:
        return max((p.end for p in self.trajectories), default=0.0)

    @property
    def ee_path_length(self) -> float:
        return sum(p.ee_path_length for p in self.trajectories)


class PlanFailure(Exception):
    """A plan that cannot be made: ``reason`` is one of ``REASONS``, the message says why."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


def robot_rows(traj, sl: slice):
    """``traj`` (over the full position vector) restricted to the joints in ``sl``: a phase's trajectory."""
    if isinstance(traj, BsplineTrajectory):
        ctrl = [c[sl] for c in traj.control_points()]
        return BsplineTrajectory(traj.basis(), ctrl)
    return traj.Block(sl.start, 0, sl.stop - sl.start, 1)


def end_configuration(scene: PlanningScene, q: np.ndarray, phases: list[Phase]) -> np.ndarray:
    """``q`` with each robot of ``phases`` where its last phase ends."""
    out = q.copy()
    for p in sorted(phases, key=lambda p: p.end):
        out[scene.slice(p.robot)] = p.trajectory.value(p.trajectory.end_time()).ravel()
    return out
