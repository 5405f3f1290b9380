"""The planner interface: ``plan(action, state) -> PlanResult`` for the bimanual iiwas and the
UR5 with suction. A plan is a list of phases (approach, descend, lift, transfer, place,
retreat), each a joint trajectory of one robot plus the gripper flag during that phase."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import BsplineTrajectory

from calibration.errors import InputError
from planners.actions import Action
from planners.motion.geometry import Place
from planners.motion.ik import EETarget, solve_ik
from planners.motion.scene import HeldObject, PlanningScene
from planners.motion.segments import straight_segment
from planners.motion.trajopt import TrajOptOptions, optimize_motion
from planners.motion.verify import verify

REASONS = ("ok", "unreachable", "ik_infeasible", "not_converged", "verification_failed")
PREGRASP = 0.12  # m above the grasp point
LIFT = 0.12  # m lifted straight up after grasping
RELATION_OFFSET = 0.12  # m from the reference object for "left of X" etc.
RELATIONS = {"left of": (0, 1), "right of": (0, -1), "front of": (-1, 0), "behind": (1, 0), "next to": (0, 1)}


@dataclass(frozen=True)
class MotionState:
    """The world as the motion planner needs it: joint positions per robot, object centres
    (world xyz, or a RigidTransform) and full object sizes (x, y, z) in metres."""

    q: dict[str, np.ndarray]
    object_poses: dict[str, object]
    object_sizes: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def position(self, name: str) -> np.ndarray:
        if name not in self.object_poses:
            raise InputError(f"unknown object {name!r}; the state has {sorted(self.object_poses)}", field="objects")
        pose = self.object_poses[name]
        return np.asarray(pose.translation() if isinstance(pose, RigidTransform) else pose, dtype=float).reshape(3)

    def size(self, name: str) -> np.ndarray:
        if name not in self.object_sizes:
            raise InputError(f"no size for object {name!r} in the state", field="object_sizes")
        return np.asarray(self.object_sizes[name], dtype=float).reshape(3)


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
        return sum(p.trajectory.end_time() for p in self.trajectories)

    @property
    def ee_path_length(self) -> float:
        return sum(p.ee_path_length for p in self.trajectories)


class _Failure(Exception):
    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


def _robot_rows(traj, sl: slice):
    """``traj`` restricted to the joints in ``sl``."""
    if isinstance(traj, BsplineTrajectory):
        ctrl = [c[sl] for c in traj.control_points()]
        return BsplineTrajectory(traj.basis(), ctrl)
    return traj.Block(sl.start, 0, sl.stop - sl.start, 1)


class MotionPlanner:
    """Shared pick-move-place logic; subclasses choose the grasp point and the robots."""

    gripper_name = "grasp"

    def __init__(self, scene: PlanningScene, opts: TrajOptOptions = TrajOptOptions()):
        self.scene = scene
        self.opts = opts

    # -- what subclasses define -----------------------------------------------------------
    def grasp_height(self, size: np.ndarray) -> float:
        """Height of the EE frame above the object's bottom when grasping."""
        raise NotImplementedError

    def held(self, robot: str, size: np.ndarray) -> HeldObject:
        raise NotImplementedError

    # -- targets --------------------------------------------------------------------------
    def _places(self, name: str) -> list[Place]:
        return [p for p in self.scene.places if p.name == name]

    def resolve_target(self, target: str, state: MotionState, moved: str, side: str | None) -> Place:
        """The place (object bottom position) that ``target`` means for ``side``'s robot."""
        places = self._places(target)
        if places:
            match = [p for p in places if p.side in (None, side)]
            if not match:
                raise _Failure("unreachable", f"{target!r} is not on the {side} arm's side")
            return match[0]
        for rel, (dx, dy) in RELATIONS.items():
            if target.startswith(rel + " "):
                ref = target[len(rel) + 1:]
                c, sz = state.position(ref), state.size(ref)
                off = RELATION_OFFSET + 0.5 * max(sz[0], sz[1])
                return Place(target, (c[0] + dx * off, c[1] + dy * off, c[2] - sz[2] / 2))
        ref = target[3:] if target.startswith("on ") or target.startswith("in ") else target
        if ref in state.object_poses and ref != moved:
            c, sz = state.position(ref), state.size(ref)
            return Place(target, (c[0], c[1], c[2] + sz[2] / 2), release_height=0.03)
        known = sorted({p.name for p in self.scene.places} | set(state.object_poses))
        raise InputError(f"unknown target {target!r}; known places and objects: {known}", field="target")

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
        and 5 mm clear of obstacles (a grasp puts the fingertips 1 cm above the table)."""
        return all(solve_ik(self.scene, robot, EETarget(tuple(p)), self._seeds(robot, q, p),
                            min_distance=0.005, limit_margin=0.1) is not None for p in points)

    # -- planning -------------------------------------------------------------------------
    def candidate_robots(self, action: Action) -> list[str]:
        return [r.name for r in self.scene.robots]

    def plan(self, action: Action, state: MotionState) -> PlanResult:
        """Plan ``action`` from ``state``; a failure is a result with its reason."""
        t0 = time.perf_counter()
        q = self.scene.full_q(state.q)
        stats: dict = {"phases": []}
        phases: list[Phase] = []
        robot = None
        try:
            for obj in action.objects:
                robot, new = self._plan_object(action, state, obj, q, stats)
                phases += new
                q = self._end_q(q, robot, new)
        except _Failure as f:
            stats["detail"] = str(f)
            return PlanResult(False, f.reason, [], time.perf_counter() - t0, stats, robot)
        return PlanResult(True, "ok", phases, time.perf_counter() - t0, stats, robot)

    def _end_q(self, q: np.ndarray, robot: str, phases: list[Phase]) -> np.ndarray:
        out = q.copy()
        last = phases[-1].trajectory
        out[self.scene.slice(robot)] = last.value(last.end_time()).ravel()
        return out

    def _plan_object(self, action, state, obj, q, stats):
        c, size = state.position(obj), self.scene_size(state, obj)
        bottom = c[2] - size[2] / 2
        grasp = np.array([c[0], c[1], bottom + self.grasp_height(size)])
        errors = []
        for robot in self.candidate_robots(action):
            side = self.scene.robot(robot).side
            try:
                place = self.resolve_target(action.target, state, obj, side)
            except _Failure as f:
                errors.append(str(f))
                continue
            goal = np.array(place.position) + [0, 0, place.release_height + self.grasp_height(size)]
            if not self.reachable(robot, q, [grasp, grasp + [0, 0, PREGRASP], goal]):
                errors.append(f"{robot} cannot reach {obj!r} and {action.target!r}")
                continue
            return robot, self._pick_and_place(robot, q, grasp, goal, place, size, stats)
        raise _Failure("unreachable", "; ".join(errors) or "no robot")

    def scene_size(self, state: MotionState, obj: str) -> np.ndarray:
        return state.size(obj)

    def _pick_and_place(self, robot, q, grasp, goal, place, size, stats) -> list[Phase]:
        free, held = self.scene, self.scene.with_held(self.held(robot, size))
        pre = grasp + [0, 0, PREGRASP]
        phases: list[Phase] = []
        q = self._move(phases, "approach", free, robot, q, pre, False, stats)
        q = self._straight(phases, "descend", free, robot, q, grasp, False)
        q = self._straight(phases, "lift", held, robot, q, grasp + [0, 0, LIFT], True)
        if place.hold:
            self._move(phases, "transfer", held, robot, q, goal, True, stats)
            return phases
        if place.release_height == 0.0:
            q = self._move(phases, "transfer", held, robot, q, goal + [0, 0, PREGRASP], True, stats)
            q = self._straight(phases, "place", held, robot, q, goal, True)
        else:
            q = self._move(phases, "transfer", held, robot, q, goal, True, stats)
        self._straight(phases, "retreat", free, robot, q, goal + [0, 0, 0.08], False)
        return phases

    def _move(self, phases, name, scene, robot, q, p, gripper, stats) -> np.ndarray:
        q_goal = self.ik(robot, q, p, scene, margin=self.opts.margin)
        if q_goal is None:
            raise _Failure("ik_infeasible", f"{name}: no collision-free IK for {robot} at {np.round(p, 3)}")
        res = optimize_motion(scene, robot, q, EETarget(tuple(p)), q_goal_guess=q_goal,
                              via=lambda: self._vias(scene, robot, q, q_goal), opts=self.opts)
        stats["phases"].append({"phase": name, **res.stats})
        if not res.success:
            raise _Failure(res.reason, f"{name}: {res.stats}")
        return self._add(phases, name, scene, robot, res.trajectory, gripper, res.verification)

    def _vias(self, scene, robot, q, q_goal) -> list[list[np.ndarray]]:
        """Alternative initialisations: through the home posture, and through a raised midpoint."""
        sl = scene.slice(robot)
        home = q.copy()
        home[sl] = scene.robot(robot).home
        mid = 0.5 * (scene.ee_pose(robot, q).translation() + scene.ee_pose(robot, q_goal).translation())
        q_mid = solve_ik(scene, robot, EETarget(tuple(mid + [0, 0, 0.2]), pos_tol=0.05), [home], min_distance=0.02)
        return [[home]] + ([[q_mid]] if q_mid is not None else [])

    def _straight(self, phases, name, scene, robot, q, p, gripper) -> np.ndarray:
        traj = straight_segment(scene, robot, q, p)
        if traj is None:
            raise _Failure("ik_infeasible", f"{name}: straight segment of {robot} to {np.round(p, 3)} has no IK")
        check = verify(scene, robot, traj)
        if not check.ok:
            raise _Failure("verification_failed", f"{name}: {check.reason}")
        return self._add(phases, name, scene, robot, traj, gripper, check)

    def _add(self, phases, name, scene, robot, traj, gripper, check) -> np.ndarray:
        phases.append(Phase(name, robot, _robot_rows(traj, self.scene.slice(robot)), gripper, scene.held,
                            check.ee_path_length))
        return traj.value(traj.end_time()).ravel()


class BimanualPlanner(MotionPlanner):
    """Two iiwa7 arms with rigid hands: top-down grasps at mid-height of the object."""

    def grasp_height(self, size):
        return float(min(max(size[2] / 2, 0.035), max(size[2] - 0.01, 0.01)))

    def held(self, robot, size):
        # The EE frame sits grasp_height above the bottom: the centre is below it by the rest.
        return HeldObject(robot, tuple(size), offset=float(self.grasp_height(size) - size[2] / 2))

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is None:
            return [r.name for r in self.scene.robots]
        named = [r.name for r in self.scene.robots if r.side == action.arm]
        if not named:
            raise InputError(f"no {action.arm} arm in this scene", field="arm")
        return named


class SuctionPlanner(MotionPlanner):
    """The UR5 with a suction cup: contact on the top face, tool axis down."""

    gripper_name = "suction"

    def grasp_height(self, size):
        return float(size[2])

    def held(self, robot, size):
        # Tool z points down into the object: its centre is half its height along +z.
        return HeldObject(robot, tuple(size), offset=float(size[2] / 2))

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is not None:
            raise InputError(f"this station has one arm; the action names the {action.arm!r} arm", field="arm")
        return [r.name for r in self.scene.robots]


def planner_for(station_name: str, scene: PlanningScene) -> MotionPlanner:
    """The planner of a station: ``bimanual`` → :class:`BimanualPlanner`, else suction."""
    return BimanualPlanner(scene) if station_name == "bimanual" else SuctionPlanner(scene)
