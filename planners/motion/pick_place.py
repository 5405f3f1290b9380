"""The steps of a pick and place, written once for every driver: :func:`pick` checks that a
robot reaches an object and its target and gives the generator :func:`pick_and_place`, which
yields each :class:`Step` and is sent the full configuration after it, then returns the
object's yaw. Its halves, :func:`take` (approach, descend, lift) and :func:`put` (transfer,
place or settle, retreat), serve the hand-over too. :func:`pick_scenes` are the scenes of a
pick: every object an obstacle, then all but the picked one."""
from __future__ import annotations

from dataclasses import replace

from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from planners.motion.geometry import Place
from planners.motion.grasps import PREGRASP, Grasp, Grasps, held_object
from planners.motion.ik import EETarget, seeds_toward, solve_ik
from planners.motion.results import PlanFailure
from planners.motion.scene import HELD_GEOMETRY, PlanningScene
from planners.motion.segments import HOLD_TOL
from planners.motion.state import MotionState
from planners.motion.steps import Step
from planners.motion.timing import NEAR_TABLE_EE_SPEED
from planners.motion.targets import placed, resolve_target, tool_goal

LIFT = 0.12  # m lifted straight up after grasping
SIDE_LIFT = 0.02  # m an object grasped from the side is raised while backing out
# A tall object hangs far below the seal that holds it by its top: carried at full speed, it
# swings the seal past its leak distance (a 0.5 kg, 21 cm bottle fell off the UR5's cup at the
# start of the transfer, its seal 8.6 mm off, where cans of 12-13.5 cm held), so its carry is
# capped at the speed of the moves near the table.
TALL = 0.15  # m
# Carried, an object hangs up to ~5 mm below where its seal formed and swings ~4 mm about it:
# planned at its full size plus this, it no longer scrapes a neighbour it passes just over.
CARRY_MARGIN = 0.01  # m


def pick(grasps: Grasps, target: str, state: MotionState, obj: str, q, robot: str, spots: MotionState | None = None):
    """``robot`` taking ``obj`` to ``target``: (its :func:`pick_and_place` steps, the
    object's centre afterwards), the place a free spot among the objects of ``spots``
    (default ``state``); PlanFailure when the target is not on that arm's side or out of
    its reach."""
    scene = grasps.scene
    grasp = grasps.point(state, obj)
    place = resolve_target(scene, target, spots or state, obj, scene.robot(robot).side)
    goal = tool_goal(place, state, obj, grasp)
    if not grasps.reachable(robot, q, [grasp, grasp + [0, 0, PREGRASP], goal]):
        raise PlanFailure("unreachable", f"{robot} cannot reach {obj!r} and {target!r}")
    return pick_and_place(grasps, robot, q, state, obj, grasp, goal, place), placed(place, state, obj)


def pick_and_place(grasps: Grasps, robot, q, state, obj, grasp, goal, place: Place):
    """The motions of one pick and place, as a generator: it yields each :class:`Step`
    and is sent the full configuration after it; it returns the object's yaw afterwards."""
    scene = grasps.scene
    approach, free = pick_scenes(scene, state, obj, q)
    at_goal = solve_ik(scene, robot, EETarget(tuple(goal)), seeds_toward(scene, robot, q, goal), min_distance=None)
    chosen = grasps.choose(robot, q, grasp, at_goal, free, state, obj)
    goal = goal + [0, 0, chosen.point[2] - grasp[2]]  # held higher up, put down as high
    held, R_EO = yield from take(scene, robot, state, obj, chosen, approach, free)
    return (yield from put(scene, robot, held, free, goal, place, chosen.side, None if chosen.side else at_goal, R_EO))


def take(scene: PlanningScene, robot, state: MotionState, obj: str, grasp: Grasp, approach: PlanningScene,
         free: PlanningScene):
    """Approach, descend to ``grasp`` and lift: the steps, then the scene with ``obj``
    held and its rotation in the tool frame."""
    R_grasp = scene.ee_pose(robot, grasp.q).rotation()
    q = yield Step("move", "approach", approach, robot,
                   EETarget(tuple(grasp.pre), rotation=tuple(R_grasp.matrix().ravel()), angle_tol=HOLD_TOL), near=grasp.q)
    q = yield Step("straight", "descend", free, robot, grasp.point)
    X_EO = scene.ee_pose(robot, q).inverse() @ RigidTransform(RotationMatrix.MakeZRotation(state.yaw(obj)),
                                                              state.position(obj))
    held = free.with_held(held_object(robot, state, obj, X_EO, grasp.side))
    # The neighbours the object touches where it stands do not block its lift straight up.
    lifted = held.without({a if b.startswith(HELD_GEOMETRY) else b for a, b in held.colliding_pairs(q)
                           if a.startswith(HELD_GEOMETRY) or b.startswith(HELD_GEOMETRY)})
    # Up, or for a side grasp (there may be something over it) back out the way it came, raised a little.
    yield Step("straight", "lift", lifted, robot,
               grasp.pre + [0, 0, SIDE_LIFT] if grasp.side else grasp.point + [0, 0, LIFT], True)
    return held, X_EO.rotation()


def put(scene: PlanningScene, robot, held: PlanningScene, free: PlanningScene, goal, place: Place, side, near_goal,
        R_EO):
    """Carry the held object to ``goal`` (the tool's position there) and put it down,
    drop it or hold it out as ``place`` asks, then retreat: the steps, then its yaw."""
    above = place.release_height == 0.0 and not place.hold  # put down: first over the spot
    obj = held.held_by(robot)
    # (Backed out from under something, a side-grasped object starts its carry too close to it.)
    tall, carried = obj.size[2] > TALL, held.with_held(replace(obj, margin=0.0 if side else CARRY_MARGIN))
    q = yield Step("move", "transfer", carried, robot, EETarget(tuple(goal + [0, 0, PREGRASP * above]),
                                                             tool_down=not side, upright=side), True, near=near_goal,
                   ee_speed=NEAR_TABLE_EE_SPEED if tall else None)
    if above:
        q = yield Step("straight", "place", held, robot, goal, True)
    elif not place.hold:
        q = yield Step("settle", "settle", held, robot, gripper=True)
    yaw = float(RollPitchYaw(scene.ee_pose(robot, q).rotation() @ R_EO).yaw_angle())
    if not place.hold:
        yield Step("straight", "retreat", free, robot, goal + [0, 0, 0.08])
    return yaw


def pick_scenes(scene: PlanningScene, state: MotionState, obj: str, q) -> tuple[PlanningScene, PlanningScene]:
    """The scenes of one pick: ``approach`` (every object an obstacle) and ``free`` (all but
    ``obj``). An object the robots touch at the start (one held from an earlier action)
    is no obstacle."""
    touching = {b for pair in scene.with_obstacles(state.boxes()).colliding_pairs(q) for b in pair
                if b.startswith("object ")}
    others = tuple(b for b in state.boxes(exclude=(obj,)) if b.name not in touching)
    free = scene.with_obstacles(others)
    target = tuple(b for b in state.boxes() if b.name == f"object {obj}" and b.name not in touching)
    return free.with_obstacles(target), free
