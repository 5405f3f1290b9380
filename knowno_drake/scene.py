"""A task's station: which station a setting runs in and where its objects stand.

:func:`station_config` turns a :class:`~knowno_drake.scenarios.base.Task` into the
:class:`station.scenario.StationConfig` that builds its Diagram.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from planners.actions import Action
from planners.motion.planner import planner_for
from planners.motion.state import MotionState
from station.layout import planning_scene
from station.objects import get_object
from station.scenario import RandomPlacement, parse_station_config
from knowno_drake.executive import object_sizes, round_objects
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task
from knowno_drake.scene_facts import scene_facts

PLACEMENT_GAP = RandomPlacement().min_gap
BIMANUAL_DEPTHS = (0.38, 0.59)  # station x where the iiwas reach tool-down


def bimanual_xy(across: float, away: float) -> list[float]:
    """Station (x, y) of a bimanual setting position: ``across`` the table (left < 0, the
    left arm's side, station +y) and ``away`` from the arms in [0.3, 0.6], mapped into the
    depths where the iiwas reach tool-down (an object next to an arm's base is too close)."""
    lo, hi = BIMANUAL_DEPTHS
    return [lo + (away - 0.3) / 0.3 * (hi - lo), -across]


def bimanual_across(xy) -> float:
    """The setting's ``across`` of a station (x, y, ...) (``bimanual_xy``'s inverse)."""
    return -xy[1]


def observation_facts(setting: str, observation) -> dict[str, tuple[str, ...]]:
    """The scene formulation's facts of what the station observes: each object's words and,
    at the bimanual station, the side and arms its observed position gives."""
    positions = ({o.name: (bimanual_across(o.position),) for o in observation.objects}
                 if setting == "bimanual" else None)
    return scene_facts(setting, observation.object_names, positions)


@functools.cache
def bimanual_planner():
    """The bimanual station's motion planner (built once: its reach check places objects)."""
    return planner_for("bimanual", planning_scene("bimanual"))


def motion_state(where: dict[str, list[float]]) -> MotionState:
    """The objects at their station (x, y), resting on the table, as the motion planner sees them."""
    return MotionState({}, {n: (*xy, get_object(n).extent[2] / 2) for n, xy in where.items()}, object_sizes(where),
                       round=round_objects(where))


def _clear_of(name: str, across: float, away: float, placed: list[tuple[str, list[float]]],
              entries: list[Action]) -> list[float]:
    """The station (x, y) of a bimanual position, or the nearest one where ``name``
    overlaps no object in ``placed``, the same arms reach it, and each of the acceptable
    ``entries`` that move it is within its arm's reach (the motion planner's own check:
    the sampler draws the positions independently, and only which arms reach an object
    carries meaning). An object no entry moves, with no free spot left where the same arms
    reach, goes to the nearest free spot of the table."""
    bimanual = get_setting("bimanual")
    arms = bimanual.reachable_arms(across)

    def fits(p):
        free = all(math.dist(p, q) >= get_object(name).footprint_radius
                   + get_object(other).footprint_radius + PLACEMENT_GAP for other, q in placed)
        return free and all(bimanual_planner().reaches(a, motion_state({**dict(placed), name: p}))
                            for a in entries)
    want = bimanual_xy(across, away)

    def same_arms(p):
        return bimanual.reachable_arms(bimanual_across(p)) == arms
    grid = [[float(x), -float(a)] for x in np.linspace(*BIMANUAL_DEPTHS, 8)
            for a in np.linspace(-bimanual.HALF_WIDTH, bimanual.HALF_WIDTH, 31)]
    candidates = sorted((p for p in grid if same_arms(p) or not entries),
                        key=lambda p: (not same_arms(p), math.dist(p, want)))
    return next((p for p in [want, *candidates] if fits(p)), want)


def station_config(task: Task, *, seed: int = 0):
    """The station config of ``task``: its objects (bimanual ones where the setting put
    them, moved where they overlap or where the arm of a first-step acceptable entry does
    not reach them; the rest at seeded random places), no cameras (the oracle observes)."""
    positions, placed = task.meta.get("positions", {}), []
    entries = [Action.from_entry(e) for e in get_setting(task.setting).acceptable_at(task, ())] if positions else []
    for o in task.objects:
        if o in positions:
            placed.append((o, _clear_of(o, *positions[o], placed, [a for a in entries if o in a.objects])))
    where = dict(placed)
    objects = [{"name": o, **({"position": where[o]} if o in where else {})}
               for o in task.objects]
    return parse_station_config({"station": get_setting(task.setting).STATION, "objects": objects, "cameras": [],
                           "random_placement": {"seed": seed}}, path=f"task {task.id}")
