"""How a station's tool takes an object: :class:`Grasps` says where (``point``), how the
hand may turn (``finger_axis``, ``side_approaches``), whether a robot reaches there
(``reachable``) and finds a collision-free :class:`Grasp` (``choose``): top-down first, else
from the side. :class:`HandGrasps` is the iiwa's rigid hand, :class:`SuctionGrasps` the UR5's
suction cup; :func:`held_object` is the grasped object as the scene carries it."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from planners.motion.ik import EETarget, seeds_toward, solve_ik
from planners.motion.results import PlanFailure
from planners.motion.scene import HeldObject, PlanningScene
from planners.motion.state import MotionState

PREGRASP = 0.12  # m above the grasp point
GRASP_CLEARANCE = 0.005  # m kept from everything at a grasp (its fingertips are 1 cm above the table)
FINGER_GAP = 0.11  # m between the iiwa hand's rigid fingers
SIDE_BELOW_TOP = 0.03  # m under an object's top where a side grasp holds it (the arm stays off the table)


class Grasp(NamedTuple):
    """A collision-free configuration ``q`` at the grasp, the tool's ``point`` there, the
    ``pre``-grasp point the approach ends at, and whether it is a ``side`` grasp."""

    q: np.ndarray
    point: np.ndarray
    pre: np.ndarray
    side: bool


class Grasps:
    """The grasps of a tool in ``scene``; subclasses say where it takes an object."""

    def __init__(self, scene: PlanningScene):
        self.scene = scene

    def point(self, state: MotionState, obj: str) -> np.ndarray:
        """Where the EE frame goes to grasp ``obj`` (world xyz, tool down)."""
        raise NotImplementedError

    def finger_axis(self, state: MotionState, obj: str) -> np.ndarray | None:
        """The world direction the hand must close along to grasp ``obj``, or None (any)."""
        return None

    def side_approaches(self, robot: str, state: MotionState, obj: str) -> list[np.ndarray]:
        """Horizontal directions ``robot`` may grasp ``obj`` from the side along (none: top-down only)."""
        return []

    def reachable(self, robot: str, q: np.ndarray, points) -> bool:
        """True when ``robot`` reaches every point tool-down with 0.1 rad inside its joint limits
        and GRASP_CLEARANCE clear of the fixtures."""
        return all(solve_ik(self.scene, robot, EETarget(tuple(p)), seeds_toward(self.scene, robot, q, p),
                            min_distance=GRASP_CLEARANCE, limit_margin=0.1) is not None for p in points)

    def choose(self, robot, q, grasp, at_goal, free: PlanningScene, state: MotionState, obj: str) -> Grasp:
        """The grasp of ``obj`` at the point ``grasp`` in ``free`` (the scene without it):
        top-down first (the hand closing along ``finger_axis`` either way when the object
        asks for one, else preferably as it does in ``at_goal``, a configuration at the
        goal), then from the side along each of ``side_approaches``, SIDE_BELOW_TOP under
        the object's top (seeded by a side pose above it: a top-down seed rarely converges
        to one); ``blocked`` when the neighbours leave none."""
        axis = self.finger_axis(state, obj)
        if axis is None and at_goal is not None:  # any yaw: first the hand's at the goal, so the wrist need not turn
            axis = self.scene.ee_pose(robot, at_goal).rotation().matrix()[:, 1]
        for a in [tuple(axis), tuple(-axis), None] if axis is not None else [None]:
            q_grasp = solve_ik(free, robot, EETarget(tuple(grasp), finger_axis=a), seeds_toward(self.scene, robot, q, grasp),
                               min_distance=GRASP_CLEARANCE)
            if q_grasp is not None:
                return Grasp(q_grasp, grasp, grasp + [0, 0, PREGRASP], False)
        top = state.position(obj)[2] + state.size(obj)[2] / 2
        side = np.array([grasp[0], grasp[1], max(grasp[2], top - SIDE_BELOW_TOP)])
        directions = self.side_approaches(robot, state, obj)
        above = solve_ik(self.scene, robot, EETarget(tuple(side + [0, 0, PREGRASP]), tool_down=False, upright=True),
                         seeds_toward(self.scene, robot, q, side), min_distance=None) if directions else None
        for d in directions if above is not None else []:
            q_grasp = solve_ik(free, robot, EETarget(tuple(side), axis=tuple(d), upright=True),
                               [above, *seeds_toward(self.scene, robot, q, side)], min_distance=GRASP_CLEARANCE)
            pre = side - PREGRASP * d  # backing out along the approach must be possible too
            if q_grasp is not None and solve_ik(self.scene, robot, EETarget(tuple(pre), rotation=tuple(
                    self.scene.ee_pose(robot, q_grasp).rotation().matrix().ravel())), [q_grasp], min_distance=None) is not None:
                return Grasp(q_grasp, side, pre, True)
        raise PlanFailure("blocked", f"no collision-free grasp of {obj!r} for {robot}")


def held_object(robot, state: MotionState, obj: str, X_EO: RigidTransform, side: bool) -> HeldObject:
    """``obj`` held by ``robot`` at the pose ``X_EO`` in the tool frame: its box (or
    cylinder) at its yaw there."""
    p = X_EO.translation()
    M = (RotationMatrix.MakeYRotation(np.pi / 2) @ X_EO.rotation() if side else X_EO.rotation()).matrix()
    return HeldObject(robot, tuple(state.size(obj)), offset=float(p[0] if side else p[2]),
                      yaw=float(np.arctan2(M[1, 0], M[0, 0])), round=obj in state.round, side=side,
                      shift=(0.0, 0.0) if side else (float(p[0]), float(p[1])))


class HandGrasps(Grasps):
    """The iiwa's rigid hand: top-down at mid-height of the object, across an elongated one,
    from the side for a tall one that fits between the fingers."""

    def point(self, state, obj):
        c, size = state.position(obj), state.size(obj)
        height = min(max(size[2] / 2, 0.035), max(size[2] - 0.01, 0.01))  # above the bottom
        return np.array([c[0], c[1], c[2] - size[2] / 2 + height])

    def finger_axis(self, state, obj):
        """Across an elongated object (one horizontal extent 20 % over the other): the fingers
        straddle its narrow side instead of landing on it."""
        sx, sy = state.size(obj)[:2]
        yaw = state.yaw(obj) + (np.pi / 2 if sx > 1.2 * sy else 0.0)
        return np.array([np.cos(yaw), np.sin(yaw), 0.0]) if max(sx, sy) > 1.2 * min(sx, sy) else None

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


class SuctionGrasps(Grasps):
    """The UR5's suction cup: contact on the top face (the observed suction point), tool axis down."""

    def point(self, state, obj):
        return state.suction_point(obj)
