"""Concurrent motions of two robots of one :class:`PlanningScene`: one
KinematicTrajectoryOptimization over the full position vector (both arms' joints free),
minimum-distance constraints at the collision samples (arm-arm, arm-obstacle and, with a
held object, arm-object), Toppra retiming and dense verification over both arms.

:func:`plan_dual` moves each robot to its own goal at the same time (two picks);
:func:`plan_handover` is an arm-to-arm hand-over: the giver carries a held object to a
hand-over pose while the receiver's tool comes to meet it, facing the giver's.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calibration.errors import InputError
from planners.motion.ik import EETarget, solve_ik
from planners.motion.scene import HeldObject, PlanningScene
from planners.motion.timing import retime
from planners.motion.trajopt import TrajOptOptions, default_vias, optimize_goals
from planners.motion.verify import Verification, verify

HANDOVER_GAP = 0.06  # m between the held object's far face and the receiver's tool frame


@dataclass
class DualResult:
    """Outcome of a concurrent motion: the timed trajectory over the full position vector."""

    success: bool
    reason: str
    trajectory: object | None = None
    verification: Verification | None = None
    stats: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return self.trajectory.end_time() - self.trajectory.start_time() if self.trajectory is not None else 0.0


def verify_robots(scene: PlanningScene, robots, traj, clearance: float = 0.0) -> Verification:
    """Dense verification of a full-vector ``traj`` at <= 1 cm of travel of every robot's end
    effector: :func:`verify` (with ``clearance``) sampled along each robot in turn; EE path
    lengths add up."""
    checks = []
    for robot in robots:
        checks.append(verify(scene, robot, traj, clearance=clearance))
        if not checks[-1].ok:
            return checks[-1]
    return Verification(True, "ok", sum(c.samples for c in checks), sum(c.ee_path_length for c in checks),
                        checks[0].joint_path_length)


def _vias(scene: PlanningScene, robots, q0: np.ndarray, q1: np.ndarray) -> list[list[np.ndarray]]:
    """Alternative initialisations, all arms at once: through raised midpoints of their
    tool paths (trajopt.default_vias' last, or home when its IK fails), through home, then
    each arm through home alone (the other straight: one giving way)."""
    home, raised = q0.copy(), q0.copy()
    for r in robots:
        sl = scene.slice(r)
        home[sl] = scene.robot(r).home
        raised[sl] = default_vias(scene, r, q0, q1)[-1][0][sl]
    out = [[raised], [home]]
    for r in robots:
        via = 0.5 * (q0 + q1)
        via[scene.slice(r)] = home[scene.slice(r)]
        out.append([via])
    return out


def optimize_dual(scene: PlanningScene, q0: np.ndarray, q1: np.ndarray, robots=None,
                  opts: TrajOptOptions = TrajOptOptions()):
    """The concurrent path of ``robots`` (default: all) from ``q0`` to ``q1`` (full position
    vectors), verified densely; a :class:`planners.motion.trajopt.MotionResult`. Carrying a
    held object (a hand-over), the raised initialisation goes first: the object is lifted
    over what stands in its way."""
    robots = tuple(robots or (r.name for r in scene.robots))
    return optimize_goals(scene, q0, {r: q1 for r in robots}, q_goal_guess=q1,
                          via=lambda: _vias(scene, robots, q0, q1), opts=opts, via_first=scene.held is not None,
                          check=lambda traj: verify_robots(scene, robots, traj, opts.clearance))


def _check_robots(scene: PlanningScene, robots) -> None:
    names = [r.name for r in scene.robots]
    unknown = [r for r in robots if r not in names]
    if unknown or len(set(robots)) != len(robots):
        raise InputError(f"robots {list(robots)} must be distinct robots of the scene {names}", field="robot")


def _full(scene: PlanningScene, q0) -> np.ndarray:
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    if q0.size != scene.plant.num_positions() or not np.all(np.isfinite(q0)):
        raise InputError(f"q0 must be {scene.plant.num_positions()} finite joint positions", field="q0")
    return q0


def _timed(scene: PlanningScene, robots, q0, q1, opts, stats) -> DualResult:
    """Optimize, retime and densely re-verify the concurrent motion from ``q0`` to ``q1``."""
    if scene.in_collision(q0):
        detail = f"start in collision: {scene.colliding_pairs(q0)[:2]}"
        return DualResult(False, "blocked", stats={**stats, "detail": detail})
    res = optimize_dual(scene, q0, q1, robots, opts)
    stats = {**stats, **res.stats}
    if not res.success:
        return DualResult(False, res.reason, stats=stats)
    traj = retime(scene, res.trajectory)
    if traj is None:
        return DualResult(False, "not_converged", stats={**stats, "detail": "time-optimal retiming failed"})
    check = verify_robots(scene, robots, traj)
    if not check.ok:
        return DualResult(False, "verification_failed", stats={**stats, "detail": check.reason})
    return DualResult(True, "ok", traj, check, stats)


def goal_configuration(scene: PlanningScene, q0: np.ndarray, targets: dict[str, EETarget],
                       margin: float = TrajOptOptions().margin) -> np.ndarray | None:
    """A collision-free full position vector with every robot of ``targets`` at its target
    (solved robot after robot, each with the earlier ones at their goals), or None."""
    q = q0.copy()
    for robot, target in targets.items():
        home = q.copy()
        home[scene.slice(robot)] = scene.robot(robot).home
        q = solve_ik(scene, robot, target, [q, home], min_distance=margin)
        if q is None:
            return None
    return q


def plan_dual(scene: PlanningScene, q0, goals: dict, opts: TrajOptOptions = TrajOptOptions()) -> DualResult:
    """Move each robot of ``goals`` (robot -> :class:`EETarget` or its joint vector) to its
    goal at the same time, from the full configuration ``q0``."""
    _check_robots(scene, tuple(goals))
    q0 = _full(scene, q0)
    targets = {r: g for r, g in goals.items() if isinstance(g, EETarget)}
    for r, t in targets.items():
        if np.shape(t.position) != (3,) or not np.all(np.isfinite(t.position)):
            raise InputError(f"target of {r!r} must be 3 finite coordinates, got {t.position}", field="goals")
    joints = {r: g for r, g in goals.items() if r not in targets}
    try:
        q1 = scene.full_q({**{r.name: q0[scene.slice(r.name)] for r in scene.robots}, **joints})
    except ValueError as e:
        raise InputError(str(e), field="goals") from None
    if scene.in_collision(q1):
        return DualResult(False, "blocked", stats={"detail": f"goal in collision: {scene.colliding_pairs(q1)[:2]}"})
    q1 = goal_configuration(scene, q1, targets, opts.margin)
    if q1 is None:
        return DualResult(False, "ik_infeasible", stats={"detail": f"no collision-free IK for {sorted(targets)}"})
    return _timed(scene, tuple(goals), q0, q1, opts, {})


def handover_targets(scene: PlanningScene, giver: str, receiver: str, point, held: HeldObject) -> dict[str, EETarget]:
    """The hand-over pose: the giver's tool at ``point`` pointing (horizontally) toward the
    receiver's base, the receiver's tool facing it beyond the held object."""
    p = np.asarray(point, dtype=float)
    u = np.asarray(scene.robot(receiver).base_xyz, dtype=float) - scene.robot(giver).base_xyz
    u[2] = 0.0
    u /= np.linalg.norm(u)
    standoff = held.offset + held.size[2] / 2 + HANDOVER_GAP
    return {giver: EETarget(tuple(p), axis=tuple(u), pos_tol=0.005, angle_tol=0.1),
            receiver: EETarget(tuple(p + standoff * u), axis=tuple(-u), pos_tol=0.005, angle_tol=0.1)}


def plan_handover(scene: PlanningScene, giver: str, receiver: str, q0, held_size, point, *,
                  held_offset: float = 0.0, opts: TrajOptOptions = TrajOptOptions()) -> DualResult:
    """Arm-to-arm hand-over: ``giver`` (holding a box of ``held_size``, its centre
    ``held_offset`` m along the tool axis) carries it to ``point`` while ``receiver`` comes
    to meet it; clearance to both arms, the object and the obstacles along the whole motion."""
    _check_robots(scene, (giver, receiver))
    q0 = _full(scene, q0)
    size = np.asarray(held_size, dtype=float).reshape(-1)
    if size.size != 3 or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise InputError(f"held_size must be 3 positive sizes (m), got {held_size!r}", field="held_size")
    if np.asarray(point, dtype=float).shape != (3,) or not np.all(np.isfinite(point)):
        raise InputError(f"hand-over point must be 3 finite coordinates, got {point!r}", field="point")
    held = HeldObject(giver, tuple(float(s) for s in size), float(held_offset))
    scene = scene.with_held(held)
    q1 = goal_configuration(scene, q0, handover_targets(scene, giver, receiver, point, held), opts.margin)
    if q1 is None:
        return DualResult(False, "unreachable", stats={"detail": f"no collision-free hand-over pose at {point}"})
    return _timed(scene, (giver, receiver), q0, q1, opts, {"q_goal": q1})
