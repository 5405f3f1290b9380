"""The planner interface: ``plan(action, state) -> PlanResult`` for the bimanual iiwas and the
UR5 with suction. A plan is a list of phases (approach, descend, lift, transfer, place,
retreat), each a joint trajectory of one robot plus the gripper flag during that phase.

Every object of the state is an obstacle at its pose (a box of its full extent, the
inscribed cylinder for a round one); the
object being moved is left out only from the descent on, and is attached to the tool
while carried. Every phase is retimed time-optimally (:mod:`planners.motion.timing`)."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial

from calibration.errors import InputError
from planners.actions import Action
from planners.motion.dual import plan_dual, verify_robots
from planners.motion.ik import EETarget, solve_ik
from planners.motion.results import Phase, PlanFailure, PlanResult, end_configuration, robot_rows
from planners.motion.scene import HELD_GEOMETRY, HeldObject, PlanningScene
from planners.motion.segments import HOLD_TOL, straight_segment
from planners.motion.state import MotionState
from planners.motion.targets import placed, resolve_target, tool_goal
from planners.motion.timing import NEAR_TABLE_EE_SPEED, retime
from planners.motion.trajopt import TrajOptOptions, default_vias, optimize_motion
from planners.motion.verify import dense_samples, verify

PREGRASP = 0.12  # m above the grasp point
LIFT = 0.12  # m lifted straight up after grasping
SETTLE_S = 0.4  # s held still over a bin or drawer before the drop
GRASP_CLEARANCE = 0.005  # m kept from everything at a grasp (its fingertips are 1 cm above the table)
FINGER_GAP = 0.11  # m between the iiwa hand's rigid fingers
SIDE_BELOW_TOP = 0.03  # m under an object's top where a side grasp holds it (the arm stays off the table)
SIDE_LIFT = 0.02  # m an object grasped from the side is raised while backing out
HANDS_APART = 0.12  # m between two hands' grasps on one object (their palms are 5 cm thick)
HANDOVER_END = 0.015  # m from an object's end to a hand-over grasp


@dataclass(frozen=True)
class _Step:
    """One motion a pick and place asks for: a free ``move`` to an :class:`EETarget`, a
    ``straight`` segment to a point or a ``settle`` (holding still), in ``scene``;
    ``near`` seeds a move's IK."""

    kind: str
    name: str
    scene: PlanningScene
    robot: str
    goal: object = None
    gripper: bool = False
    near: np.ndarray | None = None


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


class MotionPlanner:
    """Shared pick-move-place logic; subclasses choose the grasp point and the robots."""

    gripper_name = "grasp"

    def __init__(self, scene: PlanningScene, opts: TrajOptOptions = TrajOptOptions(), *, together: bool = True):
        self.scene = scene
        self.opts = opts
        self.together = together  # two arms may move at once (:meth:`_plan_together`)

    # -- what subclasses define -----------------------------------------------------------
    def grasp_point(self, state: MotionState, obj: str) -> np.ndarray:
        """Where the EE frame goes to grasp ``obj`` (world xyz, tool down)."""
        raise NotImplementedError

    def finger_axis(self, state: MotionState, obj: str) -> np.ndarray | None:
        """The world direction the hand must close along to grasp ``obj``, or None (any)."""
        return None

    def side_approaches(self, robot: str, state: MotionState, obj: str) -> list[np.ndarray]:
        """Horizontal directions ``robot`` may grasp ``obj`` from the side along (none: top-down only)."""
        return []

    # -- reachability ---------------------------------------------------------------------
    def _seeds(self, robot: str, q: np.ndarray, p) -> list[np.ndarray]:
        """Current configuration, then home turned toward ``p`` (joint 1 / shoulder pan)."""
        mount = self.scene.robot(robot)
        sl = self.scene.slice(robot)
        home = q.copy()
        home[sl] = mount.home
        base = np.asarray(mount.base_xyz)
        home[sl.start] = np.arctan2(p[1] - base[1], p[0] - base[0]) - mount.base_yaw
        return [q, home]

    def ik(self, robot: str, q: np.ndarray, p, scene: PlanningScene | None = None,
           margin: float = 0.01) -> np.ndarray | None:
        return solve_ik(scene or self.scene, robot, EETarget(tuple(p)), self._seeds(robot, q, p), min_distance=margin)

    def reachable(self, robot: str, q: np.ndarray, points) -> bool:
        """True when ``robot`` reaches every point tool-down with 0.1 rad inside its joint limits
        and GRASP_CLEARANCE clear of the fixtures."""
        return all(solve_ik(self.scene, robot, EETarget(tuple(p)), self._seeds(robot, q, p),
                            min_distance=GRASP_CLEARANCE, limit_margin=0.1) is not None for p in points)

    # -- planning -------------------------------------------------------------------------
    def candidate_robots(self, action: Action) -> list[str]:
        return [r.name for r in self.scene.robots]

    def plan(self, action: Action, state: MotionState) -> PlanResult:
        """Plan ``action`` from ``state``; a failure is a result with its reason."""
        t0 = time.perf_counter()
        q = self.scene.full_q(state.q)
        state.validate()
        stats: dict = {"phases": []}
        together = self._plan_together(action, state, q, stats)
        if together is not None:
            return PlanResult(True, "ok", together, time.perf_counter() - t0, stats,
                              " and ".join(r.name for r in self.scene.robots))
        phases: list[Phase] = []
        robot = None
        try:
            for obj in action.objects:  # one after another
                robot, new, placed, yaw = self._plan_object(action, state, obj, q, stats)
                after = max((p.end for p in phases), default=0.0)
                for p in new:
                    p.start += after
                phases += new
                q = end_configuration(self.scene, q, new)
                state = state.moved(obj, placed, yaw)
        except PlanFailure as f:
            stats["detail"] = str(f)
            return PlanResult(False, f.reason, [], time.perf_counter() - t0, stats, robot)
        return PlanResult(True, "ok", phases, time.perf_counter() - t0, stats, robot)

    def _pick(self, action, state, obj, q, robot, spots: MotionState | None = None):
        """``robot`` taking ``obj`` to the action's target: (its :meth:`_pick_and_place`
        steps, the object's centre afterwards), the place a free spot among the objects of
        ``spots`` (default ``state``); PlanFailure when the target is not on that arm's side
        or out of its reach."""
        grasp = self.grasp_point(state, obj)
        place = resolve_target(self.scene, action.target, spots or state, obj, self.scene.robot(robot).side)
        goal = tool_goal(place, state, obj, grasp)
        if not self.reachable(robot, q, [grasp, grasp + [0, 0, PREGRASP], goal]):
            raise PlanFailure("unreachable", f"{robot} cannot reach {obj!r} and {action.target!r}")
        return self._pick_and_place(robot, q, state, obj, grasp, goal, place), placed(place, state, obj)

    def _plan_object(self, action, state, obj, q, stats):
        """The robot, the phases, and the object's centre and yaw afterwards, of moving ``obj``."""
        failures = []
        for robot in self.candidate_robots(action):
            try:
                steps, placed = self._pick(action, state, obj, q, robot)
            except PlanFailure as f:
                failures.append(f)
                continue
            phases: list[Phase] = []
            yaw = self._drive(steps, lambda step: self._append(phases, [step], q, stats))
            return robot, phases, placed, yaw
        if failures and all(f.reason == "unreachable" for f in failures) and action.arm is None:
            handed = self._hand_over(action, state, obj, q, stats)
            if handed is not None:
                return handed
        reason = next((f.reason for f in failures if f.reason != "unreachable"), "unreachable")
        raise PlanFailure(reason, "; ".join(map(str, failures)) or "no robot")

    # -- arm to arm -----------------------------------------------------------------------
    handover_point: tuple[float, float, float] | None = None  # where one arm hands to another

    def _hand_over(self, action, state, obj, q, stats):
        """No arm alone reaches both ``obj`` and the target: one arm that reaches the object
        takes it by one end and carries it to ``handover_point`` while the other comes to
        meet it (one 14-DoF motion), the other takes it by the other end, the first lets go,
        and the second puts it at the target. Only for an object long enough for two hands
        (HANDS_APART between the grasps, HANDOVER_END from each end). (robot, phases,
        centre, yaw) as :meth:`_plan_object`, or None when no hand-over is possible (why
        is in ``stats["hand_over"]``)."""
        size = state.size(obj)
        reach = max(size[:2]) / 2 - HANDOVER_END
        if self.handover_point is None or len(self.scene.robots) != 2 or obj in state.round or 2 * reach < HANDS_APART:
            stats["hand_over"] = f"{obj!r} cannot be handed from arm to arm here"
            return None
        yaw = state.yaw(obj) + (np.pi / 2 if size[1] > size[0] else 0.0)
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        grasp = self.grasp_point(state, obj)
        tried = []
        for giver, receiver in ((r.name, o.name) for r in self.scene.robots for o in self.scene.robots if r != o):
            ends = [e for e in (grasp + reach * axis, grasp - reach * axis)
                    if self.reachable(giver, q, [e, e + [0, 0, PREGRASP]])]
            try:
                place = resolve_target(self.scene, action.target, state, obj, self.scene.robot(receiver).side)
                goal = tool_goal(place, state, obj, grasp)  # the receiver holds it as high
                if not ends or not self.reachable(receiver, q, [goal]):
                    raise PlanFailure("unreachable", f"{giver} reaches neither end of {obj!r}" if not ends else
                                   f"{receiver} cannot reach {action.target!r}")
                phases, yaw = self._pass(giver, receiver, q, state, obj, ends[0], goal, place, stats)
            except PlanFailure as f:
                tried.append(f"{giver} to {receiver}: {f.reason} ({f})")
                continue
            return f"{giver} and {receiver}", phases, placed(place, state, obj), yaw
        stats["hand_over"] = "; ".join(tried)
        return None

    def _pass(self, giver, receiver, q0, state, obj, end, goal, place, stats) -> tuple[list[Phase], float]:
        """The phases of :meth:`_hand_over` and the object's yaw afterwards: ``giver`` takes
        ``obj`` at ``end``, ``receiver`` puts it at ``place`` (its tool at ``goal`` there)."""
        approach, free = self._scenes(state, obj, q0)
        q_grasp, at, pre, side = self._grasp(giver, q0, end, None, free, state, obj)
        if side:
            raise PlanFailure("blocked", f"{obj!r} can be taken only from the side")
        phases: list[Phase] = []

        def stage(*steps):
            return self._append(phases, steps, q0, stats)

        held, _ = self._drive(self._take(giver, state, obj, q_grasp, at, pre, False, approach, free), stage)
        q = end_configuration(self.scene, q0, phases)
        X_EO = held.held_by(giver).pose_in_tool()
        # At the hand-over the object lies along the line between the arms' bases, the giver's end toward it.
        toward = np.subtract(self.scene.robot(giver).base_xyz, self.scene.robot(receiver).base_xyz)
        X_WE = self.scene.ee_pose(giver, q)
        to_grasp = X_WE.rotation() @ -X_EO.translation()  # from the object's centre to the giver's tool
        turn = RotationMatrix.MakeZRotation(np.arctan2(toward[1], toward[0]) - np.arctan2(to_grasp[1], to_grasp[0]))
        d, point = turn @ to_grasp, np.asarray(self.handover_point, dtype=float)
        give = EETarget(tuple(point + d), rotation=tuple((turn @ X_WE.rotation()).matrix().ravel()), angle_tol=HOLD_TOL)
        q_give = self._goal("hand-over", held, giver, q, give, None)
        take_at = point + [-d[0], -d[1], d[2]]
        across = np.cross([0.0, 0.0, 1.0], d)
        across /= np.linalg.norm(across)
        q_take = next((q for q in (solve_ik(held, receiver, EETarget(tuple(take_at), finger_axis=tuple(a)),
                                            self._seeds(receiver, q_give, take_at), min_distance=GRASP_CLEARANCE)
                                   for a in (across, -across)) if q is not None), None)
        if q_take is None:
            raise PlanFailure("blocked", f"{receiver} cannot take {obj!r} at the hand-over")
        R_take = tuple(self.scene.ee_pose(receiver, q_take).rotation().matrix().ravel())
        stage(_Step("move", "hand-over", held, giver, give, True, near=q_give),
              _Step("move", "meet", held, receiver, EETarget(tuple(take_at + [0, 0, PREGRASP]), rotation=R_take,
                                                            angle_tol=HOLD_TOL), near=q_take))
        stage(_Step("straight", "descend", held, receiver, take_at))
        q = stage(_Step("settle", "take", held, receiver, gripper=True))
        X_EO_r = self.scene.ee_pose(receiver, q).inverse() @ self.scene.ee_pose(giver, q) @ X_EO
        taken = free.with_held(self._held(receiver, state, obj, X_EO_r, False))
        stage(_Step("straight", "let go", taken, giver, self.scene.ee_pose(giver, q).translation() + [0, 0, LIFT]))
        yaw = self._drive(self._put(receiver, taken, free, goal, place, False, None, X_EO_r.rotation()), stage)
        return phases, yaw

    # -- two arms at once -----------------------------------------------------------------
    def _plan_together(self, action, state, q, stats) -> list[Phase] | None:
        """Both arms at once when the action moves two objects and names no arm: each arm
        takes one (either assignment), the steps of the two picks run side by side
        (:meth:`_together`). None when the action is not such or no assignment works (why
        is in ``stats["together"]``): then the objects are moved one after another."""
        if not self.together or len(action.objects) != 2 or action.arm is not None or len(self.scene.robots) != 2:
            return None
        robots, tried = [r.name for r in self.scene.robots], []
        for objs in (action.objects, action.objects[::-1]):
            try:
                first, placed = self._pick(action, state, objs[0], q, robots[0])
                # The second object's spot keeps clear of where the first one goes.
                second, _ = self._pick(action, state, objs[1], q, robots[1],
                                       spots=state.moved(objs[0], placed, state.yaw(objs[0])))
                return self._together({robots[0]: first, robots[1]: second}, q, stats)
            except PlanFailure as f:
                tried.append(f"{robots[0]} {objs[0]!r}, {robots[1]} {objs[1]!r}: {f.reason} ({f})")
        stats["together"] = "; ".join(tried)
        return None

    def _together(self, runs: dict, q0: np.ndarray, stats) -> list[Phase]:
        """The phases of the robots' steps (robot -> :meth:`_pick_and_place` generator) side
        by side: each robot's k-th step starts with the other's, once both have finished
        their (k-1)-th."""
        phases: list[Phase] = []
        steps = {r: next(g) for r, g in runs.items()}
        while steps:
            q = self._append(phases, list(steps.values()), q0, stats)
            for r in list(steps):
                try:
                    steps[r] = runs[r].send(q)
                except StopIteration:
                    del steps[r]
        return phases

    def _stage(self, steps: list[_Step], q: np.ndarray, stats) -> tuple[list[Phase], np.ndarray]:
        """The phases of ``steps`` started together from ``q``, and the configuration after
        them: two free moves are one motion of both arms (:func:`plan_dual`); other steps
        are planned each on its own, then checked together densely."""
        scene = self._joint_scene(steps)
        if len(steps) == 2 and all(s.kind == "move" for s in steps):
            return self._move_together(scene, steps, q, stats)
        stage, out = [], q.copy()
        for s in steps:
            sl = self.scene.slice(s.robot)
            out[sl] = self._solve(s, q, stage, stats)[sl]
        if len(steps) == 2:
            check = verify_robots(scene, [s.robot for s in steps],
                                  _Together([(self.scene.slice(p.robot), p.trajectory) for p in stage], q))
            if not check.ok:
                raise PlanFailure("verification_failed", f"{steps[0].name} and {steps[1].name} together: {check.reason}")
        return stage, out

    def _move_together(self, scene, steps: list[_Step], q, stats) -> tuple[list[Phase], np.ndarray]:
        """Two free moves as one 14-DoF motion: each arm's goal solved with the other at its
        goal (the first with the second still where it is), then :func:`plan_dual`."""
        goal = q.copy()
        for s in steps:
            sl = self.scene.slice(s.robot)
            goal[sl] = self._goal(s.name, scene, s.robot, goal, s.goal, s.near)[sl]
        res = plan_dual(scene, q, {s.robot: goal[self.scene.slice(s.robot)] for s in steps}, self.opts)
        name = " and ".join(s.name for s in steps)
        stats["phases"].append({"phase": name, "robots": [s.robot for s in steps], **res.stats})
        if not res.success:
            raise PlanFailure(res.reason, f"{name} together: {res.stats.get('detail', res.stats)}")
        stage = [Phase(s.name, s.robot, robot_rows(res.trajectory, self.scene.slice(s.robot)), s.gripper,
                       scene.held_by(s.robot), float(dense_samples(scene, s.robot, res.trajectory)[2].sum()))
                 for s in steps]
        return stage, res.trajectory.value(res.trajectory.end_time()).ravel()

    def _joint_scene(self, steps: list[_Step]) -> PlanningScene:
        """The scene of steps taken together: the obstacles in each of theirs, every held object."""
        if len(steps) == 1:
            return steps[0].scene
        names = set.intersection(*({b.name for b in s.scene.obstacles} for s in steps))
        fixtures = {b.name for b in self.scene.obstacles}
        extra = tuple(b for b in steps[0].scene.obstacles if b.name in names and b.name not in fixtures)
        return self.scene.with_obstacles(extra).with_held(*(s.scene.held_by(s.robot) for s in steps))

    def _scenes(self, state: MotionState, obj: str, q) -> tuple[PlanningScene, PlanningScene]:
        """The scenes of one pick: ``approach`` (every object an obstacle) and ``free`` (all but
        ``obj``). An object the robots touch at the start (one held from an earlier action)
        is no obstacle."""
        touching = {b for pair in self.scene.with_obstacles(state.boxes()).colliding_pairs(q) for b in pair
                    if b.startswith("object ")}
        others = tuple(b for b in state.boxes(exclude=(obj,)) if b.name not in touching)
        free = self.scene.with_obstacles(others)
        target = tuple(b for b in state.boxes() if b.name == f"object {obj}" and b.name not in touching)
        return free.with_obstacles(target), free

    def _grasp(self, robot, q, grasp, at_goal, free: PlanningScene, state: MotionState, obj: str):
        """(a collision-free configuration at the grasp, the grasp point, the pre-grasp point,
        whether it is a side grasp): top-down at ``grasp`` first (the hand closing along
        ``finger_axis`` either way when the object asks for one, else preferably as it
        does in ``at_goal``, a configuration at the goal), then from the side along
        each of ``side_approaches``, SIDE_BELOW_TOP under the object's top (seeded by a side
        pose above it: a top-down seed rarely converges to one); ``blocked`` when the
        neighbours leave none."""
        axis = self.finger_axis(state, obj)
        if axis is None and at_goal is not None:  # any yaw: first the hand's at the goal, so the wrist need not turn
            axis = self.scene.ee_pose(robot, at_goal).rotation().matrix()[:, 1]
        for a in [tuple(axis), tuple(-axis), None] if axis is not None else [None]:
            q_grasp = solve_ik(free, robot, EETarget(tuple(grasp), finger_axis=a), self._seeds(robot, q, grasp),
                               min_distance=GRASP_CLEARANCE)
            if q_grasp is not None:
                return q_grasp, grasp, grasp + [0, 0, PREGRASP], False
        top = state.position(obj)[2] + state.size(obj)[2] / 2
        side = np.array([grasp[0], grasp[1], max(grasp[2], top - SIDE_BELOW_TOP)])
        directions = self.side_approaches(robot, state, obj)
        above = solve_ik(self.scene, robot, EETarget(tuple(side + [0, 0, PREGRASP]), tool_down=False, upright=True),
                         self._seeds(robot, q, side), min_distance=None) if directions else None
        for d in directions if above is not None else []:
            q_grasp = solve_ik(free, robot, EETarget(tuple(side), axis=tuple(d), upright=True),
                               [above, *self._seeds(robot, q, side)], min_distance=GRASP_CLEARANCE)
            pre = side - PREGRASP * d  # backing out along the approach must be possible too
            if q_grasp is not None and solve_ik(self.scene, robot, EETarget(tuple(pre), rotation=tuple(
                    self.scene.ee_pose(robot, q_grasp).rotation().matrix().ravel())), [q_grasp], min_distance=None) is not None:
                return q_grasp, side, pre, True
        raise PlanFailure("blocked", f"no collision-free grasp of {obj!r} for {robot}")

    @staticmethod
    def _held(robot, state: MotionState, obj: str, X_EO: RigidTransform, side: bool) -> HeldObject:
        """``obj`` held by ``robot`` at the pose ``X_EO`` in the tool frame: its box (or
        cylinder) at its yaw there."""
        p = X_EO.translation()
        M = (RotationMatrix.MakeYRotation(np.pi / 2) @ X_EO.rotation() if side else X_EO.rotation()).matrix()
        return HeldObject(robot, tuple(state.size(obj)), offset=float(p[0] if side else p[2]),
                          yaw=float(np.arctan2(M[1, 0], M[0, 0])), round=obj in state.round, side=side,
                          shift=(0.0, 0.0) if side else (float(p[0]), float(p[1])))

    def _pick_and_place(self, robot, q, state, obj, grasp, goal, place):
        """The motions of one pick and place, as a generator: it yields each :class:`_Step`
        and is sent the full configuration after it; it returns the object's yaw afterwards."""
        approach, free = self._scenes(state, obj, q)
        at_goal = solve_ik(self.scene, robot, EETarget(tuple(goal)), self._seeds(robot, q, goal), min_distance=None)
        q_grasp, at, pre, side = self._grasp(robot, q, grasp, at_goal, free, state, obj)
        goal = goal + [0, 0, at[2] - grasp[2]]  # held higher up, put down as high
        held, R_EO = yield from self._take(robot, state, obj, q_grasp, at, pre, side, approach, free)
        return (yield from self._put(robot, held, free, goal, place, side, None if side else at_goal, R_EO))

    def _take(self, robot, state, obj, q_grasp, grasp, pre, side, approach: PlanningScene, free: PlanningScene):
        """Approach, descend to ``q_grasp`` and lift: the steps, then the scene with ``obj``
        held and its rotation in the tool frame."""
        R_grasp = self.scene.ee_pose(robot, q_grasp).rotation()
        q = yield _Step("move", "approach", approach, robot,
                        EETarget(tuple(pre), rotation=tuple(R_grasp.matrix().ravel()), angle_tol=HOLD_TOL), near=q_grasp)
        q = yield _Step("straight", "descend", free, robot, grasp)
        X_EO = self.scene.ee_pose(robot, q).inverse() @ RigidTransform(RotationMatrix.MakeZRotation(state.yaw(obj)),
                                                                       state.position(obj))
        held = free.with_held(self._held(robot, state, obj, X_EO, side))
        # The neighbours the object touches where it stands do not block its lift straight up.
        lifted = held.without({a if b.startswith(HELD_GEOMETRY) else b for a, b in held.colliding_pairs(q)
                               if a.startswith(HELD_GEOMETRY) or b.startswith(HELD_GEOMETRY)})
        # Up, or for a side grasp (there may be something over it) back out the way it came, raised a little.
        yield _Step("straight", "lift", lifted, robot, pre + [0, 0, SIDE_LIFT] if side else grasp + [0, 0, LIFT], True)
        return held, X_EO.rotation()

    def _put(self, robot, held: PlanningScene, free: PlanningScene, goal, place, side, near_goal, R_EO):
        """Carry the held object to ``goal`` (the tool's position there) and put it down,
        drop it or hold it out as ``place`` asks, then retreat: the steps, then its yaw."""
        above = place.release_height == 0.0 and not place.hold  # put down: first over the spot
        q = yield _Step("move", "transfer", held, robot, EETarget(tuple(goal + [0, 0, PREGRASP * above]),
                                                                  tool_down=not side, upright=side), True, near=near_goal)
        if above:
            q = yield _Step("straight", "place", held, robot, goal, True)
        elif not place.hold:
            q = yield _Step("settle", "settle", held, robot, gripper=True)
        yaw = float(RollPitchYaw(self.scene.ee_pose(robot, q).rotation() @ R_EO).yaw_angle())
        if not place.hold:
            yield _Step("straight", "retreat", free, robot, goal + [0, 0, 0.08])
        return yaw

    def _append(self, phases: list[Phase], steps, q0: np.ndarray, stats) -> np.ndarray:
        """Plan ``steps`` started together once every phase of ``phases`` has ended (each robot
        where its phases leave it, from ``q0``), append them; the configuration after them."""
        start = max((p.end for p in phases), default=0.0)
        new, q = self._stage(list(steps), end_configuration(self.scene, q0, phases), stats)
        for p in new:
            p.start = start
        phases.extend(new)
        return q

    @staticmethod
    def _drive(steps, answer):
        """Send each :class:`_Step` that the generator ``steps`` yields ``answer(step)`` (the
        configuration after it); the generator's return value."""
        try:
            step = next(steps)
            while True:
                step = steps.send(answer(step))
        except StopIteration as done:
            return done.value

    def _solve(self, step: "_Step", q: np.ndarray, phases: list, stats) -> np.ndarray:
        """The motion ``step`` asks for, from ``q``, appended to ``phases``; the full
        configuration after it."""
        if step.kind == "move":
            return self._move(phases, step.name, step.scene, step.robot, q, step.goal, step.gripper, stats,
                              near=step.near)
        if step.kind == "straight":
            return self._straight(phases, step.name, step.scene, step.robot, q, step.goal, step.gripper)
        return self._settle(phases, step.name, step.scene, step.robot, q)

    def _move(self, phases, name, scene, robot, q, target: EETarget, gripper, stats, near=None) -> np.ndarray:
        """A free motion of ``robot`` from ``q`` to ``target`` (its IK seeded also by ``near``,
        a configuration close to the goal)."""
        q_goal = self._goal(name, scene, robot, q, target, near)
        res = optimize_motion(scene, robot, q, target, q_goal_guess=q_goal,
                              via=lambda: default_vias(scene, robot, q, q_goal), opts=self.opts)
        stats["phases"].append({"phase": name, **res.stats})
        if not res.success:
            raise PlanFailure(res.reason, f"{name}: {res.stats}")
        return self._add(phases, name, scene, robot, res.trajectory, gripper)

    def _goal(self, name, scene, robot, q, target: EETarget, near) -> np.ndarray:
        """A collision-free configuration of ``robot`` at ``target`` (the others as in ``q``),
        its IK seeded by ``near`` first; ``blocked`` when only the objects prevent one."""
        def ik(s):
            seeds = ([near] if near is not None else []) + self._seeds(robot, q, target.position)
            return solve_ik(s, robot, target, seeds, min_distance=self.opts.margin)
        q_goal = ik(scene)
        if q_goal is None:
            blocked = scene.obstacles != self.scene.obstacles and ik(self.scene.with_held(*scene.held)) is not None
            raise PlanFailure("blocked" if blocked else "ik_infeasible",
                           f"{name}: no collision-free IK for {robot} at {np.round(target.position, 3)}"
                           + (" (objects in the way)" if blocked else ""))
        return q_goal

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


class BimanualPlanner(MotionPlanner):
    """Two iiwa7 arms with rigid hands: top-down grasps at mid-height of the object."""

    handover_point = (0.5, 0.0, 0.3)  # over the middle of the table, between the arms

    def grasp_point(self, state, obj):
        c, size = state.position(obj), state.size(obj)
        height = min(max(size[2] / 2, 0.035), max(size[2] - 0.01, 0.01))  # above the bottom
        return np.array([c[0], c[1], c[2] - size[2] / 2 + height])

    def finger_axis(self, state, obj):
        """Across an elongated object (one horizontal extent 20 % over the other): the fingers
        straddle its narrow side instead of landing on it."""
        sx, sy = state.size(obj)[:2]
        yaw = state.yaw(obj) + (np.pi / 2 if sx > 1.2 * sy else 0.0)
        return np.array([np.cos(yaw), np.sin(yaw), 0.0]) if max(sx, sy) > 1.2 * min(sx, sy) else None

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is None:
            return [r.name for r in self.scene.robots]
        named = [r.name for r in self.scene.robots if r.side == action.arm]
        if not named:
            raise InputError(f"no {action.arm} arm in this scene", field="arm")
        return named


    def side_approaches(self, robot, state, obj):
        """From the side, for a tall object that fits between the fingers (a can, a bottle):
        from the arm's base towards it, then turned by up to 90 degrees either way."""
        size = state.size(obj)
        if size[2] < 1.5 * max(size[:2]) or max(size[:2]) > FINGER_GAP - 0.02:
            return []
        toward = state.position(obj)[:2] - np.asarray(self.scene.robot(robot).base_xyz[:2])
        heading = np.arctan2(toward[1], toward[0])
        return [np.array([np.cos(heading + a), np.sin(heading + a), 0.0])
                for a in np.deg2rad([0, 30, -30, 60, -60, 90, -90])]


class SuctionPlanner(MotionPlanner):
    """The UR5 with a suction cup: contact on the top face, tool axis down."""

    gripper_name = "suction"

    def grasp_point(self, state, obj):
        return state.suction_point(obj)

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is not None:
            raise InputError(f"this station has one arm; the action names the {action.arm!r} arm", field="arm")
        return [r.name for r in self.scene.robots]


def planner_for(station_name: str, scene: PlanningScene, **options) -> MotionPlanner:
    """The planner of a station: ``bimanual`` → :class:`BimanualPlanner`, else suction
    (``options``: :class:`MotionPlanner`'s keywords)."""
    return (BimanualPlanner if station_name == "bimanual" else SuctionPlanner)(scene, **options)
