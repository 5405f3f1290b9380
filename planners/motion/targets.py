"""What an action's target means: :func:`resolve_target` turns a target ("left bin", "blue
plate", "left of red bowl", "on green block") into a :class:`Place` for one arm, a free spot
among the objects of the state (so two objects sent to one place are put side by side, not
stacked); :func:`tool_goal` and :func:`placed` are where the tool and the object end up there.
Targets are read, and relations hold, as :mod:`planners.actions` says (the success judge reads
the same table)."""
from __future__ import annotations

import numpy as np

from calibration.errors import InputError
from planners.actions import RELATION_ACROSS, RELATION_ALONG, RELATIONS, Target, relation_holds
from planners.motion.geometry import WALL, Place
from planners.motion.results import PlanFailure
from planners.motion.scene import PlanningScene
from planners.motion.state import MotionState

RELATION_OFFSET = 0.12  # m from the reference object for "left of X" etc.
SPOT_GAP = 0.012  # m kept between a placed object's footprint and any other object's
SPOT_STEP = 0.04  # m between the candidate spots tried around a place


def _ring(k: int) -> list[tuple[int, int]]:
    """The grid offsets at Chebyshev distance ``k`` from the origin."""
    return [(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1) if max(abs(i), abs(j)) == k]


def resolve_target(scene: PlanningScene, target: str, state: MotionState, moved: str, side: str | None) -> Place:
    """The place (object bottom position) that ``target`` means for ``side``'s robot in
    ``scene``; a place on a surface or next to an object is the free spot nearest to its
    nominal point. :class:`PlanFailure` when it is not on that arm's side or has no free
    spot; InputError for an unknown target."""
    places = [p for p in scene.places if p.name == target]
    goal = Target.parse(target, {p.name for p in scene.places})
    if places:
        match = [p for p in places if p.side in (None, side)]
        if not match:
            raise PlanFailure("unreachable", f"{target!r} is not on the {side} arm's side")
        place = match[0]
        if place.hold:
            return place
        if place.release_height > 0:
            return _free_spot(place, state, moved, _drop_spots(scene, place, state, moved))
        spots = [np.asarray(place.position[:2]) + SPOT_STEP * np.array(ij) for ij in [(0, 0)] + _ring(1) + _ring(2)]
        return _free_spot(place, state, moved, spots)
    ref = goal.reference
    if goal.relation is not None:
        dx, dy = RELATIONS[goal.relation].direction
        c, sz = state.position(ref), state.size(ref)
        off = RELATION_OFFSET + 0.5 * max(sz[0], sz[1])
        # Where the relation holds, nearest the nominal offset first, then across it.
        lo, hi = RELATION_ALONG
        alongs = sorted(np.arange(lo + SPOT_GAP, hi - SPOT_GAP + 1e-9, SPOT_STEP / 2), key=lambda a: abs(a - off))
        reach = RELATION_ACROSS - SPOT_GAP
        acrosses = sorted(np.arange(-reach, reach + 1e-9, SPOT_STEP / 2), key=abs)
        bottom = c[2] - sz[2] / 2
        spots = [p for p in (c[:2] + a * np.array([dx, dy]) + b * np.array([-dy, dx]) for a in alongs for b in acrosses
                             if relation_holds(a, abs(b) + SPOT_GAP))
                 if _on_surface(scene, p, _radius(state, moved), bottom)]
        return _free_spot(Place(target, (c[0], c[1], bottom)), state, moved, spots)
    if ref in state.object_poses and ref != moved:
        # On top of the stack there: what an earlier object of the action was put on it.
        c, sz = state.position(ref), state.size(ref)
        on = [n for n in state.object_poses if n not in (ref, moved) and state.position(n)[2] > c[2]
              and np.linalg.norm(state.position(n)[:2] - c[:2]) < min(sz[:2]) / 2]
        top = max([c[2] + sz[2] / 2] + [state.position(n)[2] + state.size(n)[2] / 2 for n in on])
        return Place(target, (c[0], c[1], top), release_height=0.03)
    known = sorted({p.name for p in scene.places} | set(state.object_poses))
    raise InputError(f"unknown target {target!r}; known places and objects: {known}", field="target")


def tool_goal(place: Place, state: MotionState, obj: str, grasp) -> np.ndarray:
    """Where the tool goes to release ``obj`` at ``place`` (or hold it there), holding it
    as high above its bottom as at ``grasp``."""
    grip = grasp[2] - (state.position(obj)[2] - state.size(obj)[2] / 2)
    return np.array(place.position) + [0, 0, place.release_height + grip]


def placed(place: Place, state: MotionState, obj: str) -> np.ndarray:
    """``obj``'s centre once put at ``place``."""
    return np.array(place.position) + [0, 0, state.size(obj)[2] / 2]


def _radius(state: MotionState, name: str) -> float:
    """The radius of a circle covering ``name``'s footprint at any yaw."""
    half = state.size(name)[:2] / 2
    return float(half[0]) if name in state.round else float(np.hypot(*half))


def _on_surface(scene: PlanningScene, p, radius: float, z: float) -> bool:
    """Whether a footprint of ``radius`` at xy ``p`` lies SPOT_GAP inside the top of a fixture
    at height ``z`` (the table or counter the reference stands on): not over its edge."""
    def inside(b) -> bool:
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        d = np.asarray(p) - b.center[:2]
        local = np.abs([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        return bool(np.all(local + radius + SPOT_GAP <= np.asarray(b.size[:2]) / 2))
    return any(abs(b.center[2] + b.size[2] / 2 - z) < 0.005 and inside(b) for b in scene.obstacles)


def _drop_spots(scene: PlanningScene, place: Place, state: MotionState, moved: str) -> list[np.ndarray]:
    """Where over a bin's or drawer's floor ``moved`` may be dropped: the centre first,
    then a grid SPOT_STEP apart, nearest first, wherever its footprint stays SPOT_GAP
    inside the walls (so a second object dropped there lands beside the first, not on it)."""
    centre = np.asarray(place.position[:2])
    floor = next((b for b in scene.obstacles if b.name == f"{place.container or place.name}/floor"), None)
    if floor is None:
        return [centre]
    reach = np.asarray(floor.size[:2]) / 2 - WALL - SPOT_GAP - _radius(state, moved)
    k = max(int(np.floor(reach.max() / SPOT_STEP)), 0)
    grid = sorted(((i, j) for i in range(-k, k + 1) for j in range(-k, k + 1)), key=lambda ij: np.hypot(*ij))
    spots = [centre + SPOT_STEP * np.array(ij) for ij in grid]
    return [p for p in spots if np.all(np.abs(p - floor.center[:2]) <= reach)] or [centre]


def _free_spot(place: Place, state: MotionState, moved: str, spots) -> Place:
    """``place`` at the first of the xy ``spots`` where ``moved``'s footprint (a circle
    covering it at any yaw it is put down at) keeps SPOT_GAP from every other object's;
    ``blocked`` when none is free."""
    radius = _radius(state, moved)
    for p in spots:
        if all(state.clearance(n, p, radius) >= SPOT_GAP for n in state.object_poses if n != moved):
            return Place(place.name, (float(p[0]), float(p[1]), place.position[2]), place.release_height,
                         place.side, place.hold)
    raise PlanFailure("blocked", f"no free spot for {moved!r} at {place.name!r}")
