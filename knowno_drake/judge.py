"""The success judge: a final physical state, and whether it meets a task's goal.

:func:`snapshot` reads a :class:`FinalState` (object poses, held objects) off a simulated
station; :func:`state_satisfies` and :func:`goal_reached` judge it without the plant, as a
person glancing at the scene would, so a stored state can be re-judged. Nothing else may
move: an object the actions do not move that ends away from where it started, or knocked
over, fails the task.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from planners.actions import RELATIONS, Action, Target, entry_objects
from planners.motion.geometry import WALL
from station.layout import station as station_layout
from station.objects import get_object
from station.scenario import placements
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task
from knowno_drake.scene import station_config


@dataclass(frozen=True)
class ObjectState:
    """An object at the end: its centre (world, m), the world-z row of its rotation (how
    far each body axis points up) and which arm holds it ("left"/"right", "" for a one-arm
    station, None when it is not held)."""

    position: tuple[float, float, float]
    z_row: tuple[float, float, float]
    held_by: str | None = None


@dataclass(frozen=True)
class FinalState:
    station: str
    objects: dict[str, ObjectState]
    finish: str  # "all steps done" or why it stopped

    @property
    def completed(self) -> bool:
        return self.finish == "all steps done"

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "FinalState":
        return cls(d["station"], {k: ObjectState(tuple(v["position"]), tuple(v["z_row"]), v["held_by"])
                                  for k, v in d["objects"].items()}, d["finish"])


def snapshot(station, context, finish: str) -> FinalState:
    """The final state of ``station`` in the root ``context`` (poses may be NaN after a
    diverged simulation; ``finish`` then says so and nothing is judged a success)."""
    held = {}
    for r in station.robots:
        obj = station.held_object(context, r.name)
        if obj is not None:
            held[obj] = r.side or ""
    objects = {}
    for name in station.object_bodies:
        X = station.object_pose(context, name)
        objects[name] = ObjectState(tuple(round(float(v), 5) for v in X.translation()),
                                    tuple(round(float(v), 5) for v in X.rotation().matrix()[2]),
                                    held.get(name))
    return FinalState(station.config.station, objects, finish)


# Tolerances of the success judge (m): what a person glancing at the scene would accept.
REST_TOL = 0.015  # an object's bottom this close to a surface rests on it
UPRIGHT_COS = 0.94  # about 20 degrees of tilt: more is knocked over
SURFACE_RADIUS = 0.1  # "on" a flat place (plate, cooktop, tray): centre within this of it
MOVE_TOL = 0.01  # an object the actions do not move may end this far from its start


def _half_height(name: str, o: ObjectState) -> float:
    """Half the world-z extent of ``name`` in its final orientation."""
    return 0.5 * float(np.abs(np.asarray(o.z_row)) @ np.asarray(get_object(name).extent))


def _bottom(name: str, o: ObjectState) -> float:
    return o.position[2] - _half_height(name, o)


def _top(name: str, o: ObjectState) -> float:
    return o.position[2] + _half_height(name, o)


def knocked_over(name: str, o: ObjectState) -> bool:
    """Lying on its side: a sphere or cube cannot be; a rod (axis along body x) is when its
    axis tilts up; anything else when its body z axis tilts more than ~20 degrees."""
    spec = get_object(name)
    if spec.shape == "sphere" or (spec.shape == "box" and len(set(spec.extent)) == 1):
        return False
    if spec.shape == "rod":
        return abs(o.z_row[0]) > math.sqrt(1 - UPRIGHT_COS ** 2)
    return o.z_row[2] < UPRIGHT_COS


def _in_container(layout, place, name: str, o: ObjectState) -> bool:
    """Inside a bin's or drawer's walls and resting on its floor (held above it, or dropped
    beside it, is not in it)."""
    floor = next(b for b in layout.fixtures if b.name == f"{place.container or place.name}/floor")
    inner = np.asarray(floor.size[:2]) / 2 - WALL
    inside = np.all(np.abs(np.asarray(o.position[:2]) - floor.center[:2]) < inner)
    floor_top = floor.center[2] + floor.size[2] / 2
    return bool(inside and o.held_by is None and _bottom(name, o) <= floor_top + REST_TOL)


def _on_surface(place, name: str, o: ObjectState) -> bool:
    """Upright on a flat place (a plate, the cooktop, the microwave's tray), near its centre."""
    near = math.dist(o.position[:2], place.position[:2]) < SURFACE_RADIUS
    return bool(near and o.held_by is None and not knocked_over(name, o)
                and abs(_bottom(name, o) - place.position[2]) <= REST_TOL)


def _held_for(o: ObjectState, place, arm: str | None) -> bool:
    """Held out at a hold place (pick-up, hand-over) by an arm that may serve it."""
    return o.held_by is not None and place.side in (None, o.held_by or None) \
        and arm in (None, o.held_by or None)


def _on_table(name: str, o: ObjectState) -> bool:
    """Upright on the table itself (z = 0), so not on top of anything else."""
    return o.held_by is None and not knocked_over(name, o) and _bottom(name, o) <= REST_TOL


def _by_relation(rel: str, ref: ObjectState, name: str, o: ObjectState) -> bool:
    """``rel`` ("behind", "left of", ...) of the reference, and on the table."""
    placed = RELATIONS[rel].holds(np.asarray(o.position[:2]) - ref.position[:2])
    return bool(placed and _on_table(name, o))


def _rests_on(name: str, o: ObjectState, below: str, b: ObjectState) -> bool:
    """Upright on top of ``below`` (inside it, for a bowl), over its footprint."""
    radius = max(get_object(below).footprint_radius, 0.03)
    over = math.dist(o.position[:2], b.position[:2]) < radius
    bottom = _bottom(name, o)
    if get_object(below).shape == "bowl":
        level = _bottom(below, b) - REST_TOL <= bottom <= _top(below, b) + REST_TOL
    else:
        level = abs(bottom - _top(below, b)) <= REST_TOL
    return bool(over and level and o.held_by is None and not knocked_over(name, o))


def _on_object(ref: str, objs: tuple[str, ...], state: FinalState) -> bool:
    """Every one of ``objs`` rests on ``ref``, or on one of them that does (a stack is
    what "put the blocks on X" asks for)."""
    supported, left = {ref}, list(objs)
    while left:
        nxt = next((n for n in left if any(_rests_on(n, state.objects[n], s, state.objects[s])
                                           for s in supported)), None)
        if nxt is None:
            return False
        supported.add(nxt)
        left.remove(nxt)
    return not knocked_over(ref, state.objects[ref])


def state_satisfies(state: FinalState, entry: dict) -> bool:
    """Whether the final physical ``state`` satisfies one acceptable entry, as a person
    would judge it: in a bin or drawer = inside its walls on its floor; on a plate = upright
    on it; a hold place = held by an arm that serves it; "<relation> X" = there, upright
    on the table (not stacked on anything); an object X ("on X", "in X") = resting on X,
    or on one of the moved objects that does."""
    layout = station_layout(state.station)
    objs = entry_objects(entry)
    target = Target.parse(entry["target"], {q.name for q in layout.places})
    places = [q for q in layout.places if q.name == target.place]
    if places:
        def ok(q, n):
            o = state.objects[n]
            if q.hold:
                return _held_for(o, q, entry.get("arm"))
            if any(b.name == f"{q.container or q.name}/floor" for b in layout.fixtures):
                return _in_container(layout, q, n, o)
            return _on_surface(q, n, o)
        return all(any(ok(q, n) for q in places) for n in objs)
    if target.relation is not None and target.reference in state.objects:
        ref = state.objects[target.reference]
        return all(_by_relation(target.relation, ref, n, state.objects[n]) for n in objs)
    return _on_object(target.reference, objs, state)


def displaced(config, actions: tuple[Action, ...], state: FinalState) -> list[str]:
    """The objects ``actions`` do not move that ended more than :data:`MOVE_TOL` from where
    the station config ``config`` placed them, or knocked over: the one rule of nothing
    else moves."""
    moved = {o for a in actions for o in a.objects}
    start = {p.spec.name: p.position for p in placements(config)}
    return [n for n, o in state.objects.items() if n not in moved
            and (math.dist(o.position, start[n]) > MOVE_TOL or knocked_over(n, o))]


def disturbed(task: Task, actions: tuple[Action, ...], state: FinalState, seed: int) -> list[str]:
    """:func:`displaced` in ``task``'s station placed with ``seed``."""
    return displaced(station_config(task, seed=seed), actions, state)


def goal_reached(task: Task, actions: tuple[Action, ...], state: FinalState, seed: int) -> bool:
    """Task success of carrying out ``actions`` in ``task``'s station placed with ``seed``:
    all were done, nothing else moved, and the final state meets the goal of each step, each
    step by an entry about other objects than the other steps' (one item on its plate cannot
    stand for two sorting steps)."""
    setting = get_setting(task.setting)
    met = [[frozenset(entry_objects(e)) for e in setting.acceptable_at(task, actions[:t])
            if state_satisfies(state, e)] for t in range(len(actions))]

    def distinct(t: int, used: frozenset) -> bool:
        return t == len(met) or any(distinct(t + 1, used | objs) for objs in met[t] if not objs & used)
    return state.completed and not disturbed(task, actions, state, seed) and distinct(0, frozenset())
