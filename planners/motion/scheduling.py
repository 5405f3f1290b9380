"""When the steps run: :func:`drive` answers a step generator one step at a time,
:func:`append` plans steps started together after the phases so far, and two arms work at
once: :func:`two_picks` gives each arm one object of a two-object action and
:func:`side_by_side` starts each arm's k-th step with the other's. Two free moves started
together are one 14-DoF motion (:func:`~planners.motion.dual.plan_dual`); other steps are
planned each on its own, then checked together (:func:`stage`)."""
from __future__ import annotations

import numpy as np

from planners.actions import Action
from planners.motion.dual import plan_dual, verify_robots
from planners.motion.grasps import Grasps
from planners.motion.pick_place import pick
from planners.motion.results import Phase, PlanFailure, end_configuration, robot_rows
from planners.motion.scene import PlanningScene
from planners.motion.state import MotionState
from planners.motion.steps import Step, StepSolver
from planners.motion.verify import dense_samples


def drive(steps, answer):
    """Send each :class:`Step` that the generator ``steps`` yields ``answer(step)`` (the
    configuration after it); the generator's return value."""
    try:
        step = next(steps)
        while True:
            step = steps.send(answer(step))
    except StopIteration as done:
        return done.value


def append(solver: StepSolver, phases: list[Phase], steps, q0: np.ndarray, stats) -> np.ndarray:
    """Plan ``steps`` started together once every phase of ``phases`` has ended (each robot
    where its phases leave it, from ``q0``), append them; the configuration after them."""
    start = max((p.end for p in phases), default=0.0)
    new, q = stage(solver, list(steps), end_configuration(solver.scene, q0, phases), stats)
    for p in new:
        p.start = start
    phases.extend(new)
    return q


def two_picks(solver: StepSolver, grasps: Grasps, action: Action, state: MotionState, q, stats) -> list[Phase] | None:
    """Both arms at once when ``action`` moves two objects and names no arm: each arm
    takes one (either assignment), the steps of the two picks run :func:`side_by_side`.
    None when the action is not such or no assignment works (why is in
    ``stats["together"]``): then the objects are moved one after another."""
    if len(action.objects) != 2 or action.arm is not None or len(solver.scene.robots) != 2:
        return None
    robots, tried = [r.name for r in solver.scene.robots], []
    for objs in (action.objects, action.objects[::-1]):
        try:
            first, placed = pick(grasps, action.target, state, objs[0], q, robots[0])
            # The second object's spot keeps clear of where the first one goes.
            second, _ = pick(grasps, action.target, state, objs[1], q, robots[1],
                             spots=state.moved(objs[0], placed, state.yaw(objs[0])))
            return side_by_side(solver, {robots[0]: first, robots[1]: second}, q, stats)
        except PlanFailure as f:
            tried.append(f"{robots[0]} {objs[0]!r}, {robots[1]} {objs[1]!r}: {f.reason} ({f})")
    stats["together"] = "; ".join(tried)
    return None


def side_by_side(solver: StepSolver, runs: dict, q0: np.ndarray, stats) -> list[Phase]:
    """The phases of the robots' steps (robot -> step generator) side by side: each
    robot's k-th step starts with the other's, once both have finished their (k-1)-th."""
    phases: list[Phase] = []
    steps = {r: next(g) for r, g in runs.items()}
    while steps:
        q = append(solver, phases, list(steps.values()), q0, stats)
        for r in list(steps):
            try:
                steps[r] = runs[r].send(q)
            except StopIteration:
                del steps[r]
    return phases


def stage(solver: StepSolver, steps: list[Step], q: np.ndarray, stats) -> tuple[list[Phase], np.ndarray]:
    """The phases of ``steps`` started together from ``q``, and the configuration after
    them: two free moves are one motion of both arms (:func:`plan_dual`); other steps are
    planned each on its own, then checked together densely."""
    base = solver.scene
    scene = _joint_scene(base, steps)
    if len(steps) == 2 and all(s.kind == "move" for s in steps):
        return _move_together(solver, scene, steps, q, stats)
    phases, out = [], q.copy()
    for s in steps:
        sl = base.slice(s.robot)
        out[sl] = solver.solve(s, q, phases, stats)[sl]
    if len(steps) == 2:
        check = verify_robots(scene, [s.robot for s in steps],
                              _Together([(base.slice(p.robot), p.trajectory) for p in phases], q))
        if not check.ok:
            raise PlanFailure("verification_failed", f"{steps[0].name} and {steps[1].name} together: {check.reason}")
    return phases, out


def _move_together(solver: StepSolver, scene, steps: list[Step], q, stats) -> tuple[list[Phase], np.ndarray]:
    """Two free moves as one 14-DoF motion: each arm's goal solved with the other at its
    goal (the first with the second still where it is), then :func:`plan_dual`."""
    base = solver.scene
    goal = q.copy()
    for s in steps:
        sl = base.slice(s.robot)
        goal[sl] = solver.goal(s.name, scene, s.robot, goal, s.goal, s.near)[sl]
    res = plan_dual(scene, q, {s.robot: goal[base.slice(s.robot)] for s in steps}, solver.opts)
    name = " and ".join(s.name for s in steps)
    stats["phases"].append({"phase": name, "robots": [s.robot for s in steps], **res.stats})
    if not res.success:
        raise PlanFailure(res.reason, f"{name} together: {res.stats.get('detail', res.stats)}")
    phases = [Phase(s.name, s.robot, robot_rows(res.trajectory, base.slice(s.robot)), s.gripper,
                    scene.held_by(s.robot), float(dense_samples(scene, s.robot, res.trajectory)[2].sum()))
              for s in steps]
    return phases, res.trajectory.value(res.trajectory.end_time()).ravel()


def _joint_scene(base: PlanningScene, steps: list[Step]) -> PlanningScene:
    """The scene of steps taken together: the obstacles in each of theirs, every held object."""
    if len(steps) == 1:
        return steps[0].scene
    names = set.intersection(*({b.name for b in s.scene.obstacles} for s in steps))
    fixtures = {b.name for b in base.obstacles}
    extra = tuple(b for b in steps[0].scene.obstacles if b.name in names and b.name not in fixtures)
    return base.with_obstacles(extra).with_held(*(s.scene.held_by(s.robot) for s in steps))


class _Together:
    """Trajectories of different robots (``parts``: joint slice, trajectory from t = 0)
    played at once as one trajectory over the full position vector: each holds its end
    once done, the other joints stay at ``q``."""

    def __init__(self, parts, q):
        self._parts, self._q = list(parts), np.asarray(q, dtype=float)

    def rows(self) -> int:
        return self._q.size

    def start_time(self) -> float:
        return 0.0

    def end_time(self) -> float:
        return max(traj.end_time() for _, traj in self._parts)

    def value(self, t):
        q = self._q.copy()
        for sl, traj in self._parts:
            q[sl] = traj.value(min(t, traj.end_time())).ravel()
        return q.reshape(-1, 1)

    def MakeDerivative(self):  # noqa: N802 (Drake's Trajectory name)
        return _Together([(sl, traj.MakeDerivative()) for sl, traj in self._parts], np.zeros_like(self._q))
