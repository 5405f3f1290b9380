"""A task's station: which station a setting runs in and where its objects stand.

:func:`station_config` turns a :class:`~knowno_drake.scenarios.base.Task` into the
:class:`station.scenario.StationConfig` that builds its Diagram.
"""
from __future__ import annotations

import math

import numpy as np

from station.objects import get_object
from station.scenario import RandomPlacement, parse_station_config
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task

PLACEMENT_GAP = RandomPlacement().min_gap
BIMANUAL_DEPTHS = (0.38, 0.59)  # station x where the iiwas reach tool-down


def _bimanual_xy(across: float, away: float) -> list[float]:
    """Station (x, y) of a bimanual setting position: ``across`` the table (left < 0, the
    left arm's side, station +y) and ``away`` from the arms in [0.3, 0.6], mapped into the
    depths where the iiwas reach tool-down (an object next to an arm's base is too close)."""
    lo, hi = BIMANUAL_DEPTHS
    return [lo + (away - 0.3) / 0.3 * (hi - lo), -across]


def _clear_of(name: str, across: float, away: float,
              placed: list[tuple[str, list[float]]]) -> list[float]:
    """The station (x, y) of a bimanual position, or the nearest one where ``name``
    overlaps no object in ``placed`` and the same arms reach it (the sampler draws the
    positions independently; only which arms reach an object carries meaning)."""
    bimanual = get_setting("bimanual")
    arms = bimanual.reachable_arms(across)

    def free(p):
        return all(math.dist(p, q) >= get_object(name).footprint_radius
                   + get_object(other).footprint_radius + PLACEMENT_GAP for other, q in placed)
    want = _bimanual_xy(across, away)
    candidates = [[float(x), -float(a)] for x in np.linspace(*BIMANUAL_DEPTHS, 8)
                  for a in np.linspace(-bimanual.HALF_WIDTH, bimanual.HALF_WIDTH, 31)
                  if bimanual.reachable_arms(a) == arms]
    return next((p for p in [want, *sorted(candidates, key=lambda p: math.dist(p, want))]
                 if free(p)), want)


def station_config(task: Task, *, seed: int = 0):
    """The station config of ``task``: its objects (bimanual ones where the setting put
    them, moved off each other where they overlap; the rest at seeded random places), no
    cameras (the oracle observes)."""
    positions, placed = task.meta.get("positions", {}), []
    for o in task.objects:
        if o in positions:
            placed.append((o, _clear_of(o, *positions[o], placed)))
    where = dict(placed)
    objects = [{"name": o, **({"position": where[o]} if o in where else {})}
               for o in task.objects]
    return parse_station_config({"station": get_setting(task.setting).STATION, "objects": objects, "cameras": [],
                           "random_placement": {"seed": seed}}, path=f"task {task.id}")
