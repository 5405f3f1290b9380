"""The facts the ``scene`` formulation puts in the prompt: what each object is, and where.

A 270M model does not know that RedBull is caffeinated or which arm reaches an object, so
the planner is told, per object: its words from the station's object table
(``station.objects.properties``, minus the words its name already says) and, in the
bimanual setting, its side of the table and the arms that reach it (the sampler's rule,
``scenarios.bimanual``). Planners get these through ``run_mcqa(facts=...)``, never by
importing the station.
"""
from __future__ import annotations

from typing import Mapping, Sequence

from knowno_drake.scenarios import bimanual
from planners.llm.scene import ARM_ONLY
from station.objects import properties


def _position_words(x: float) -> tuple[str, ...]:
    arms = bimanual.reachable_arms(x)
    if len(arms) == 2:
        return ("middle", "both arms reach")
    return (f"{arms[0]} side", ARM_ONLY.format(arm=arms[0]), f"near the {arms[0]} bin")


def object_facts(name: str, x: float | None = None) -> tuple[str, ...]:
    """``name``'s property words and, given its table x (m, bimanual), its position words."""
    said = set(name.lower().split())
    words = tuple(w for w in properties(name) if w.lower() not in said)
    return words + (_position_words(x) if x is not None else ())


def scene_facts(setting: str, objects: Sequence[str],
                positions: Mapping[str, Sequence[float]] | None = None
                ) -> dict[str, tuple[str, ...]]:
    """Facts of each object of a scene; ``positions``: table coordinates (bimanual). None
    in sorting, where the person's preferences decide, not what an item is."""
    if setting == "sorting":
        return {}
    positions = positions or {}
    return {o: object_facts(o, positions[o][0] if o in positions else None) for o in objects}


def task_facts(task) -> dict[str, tuple[str, ...]]:
    """Facts of a scenario's objects (bimanual positions from ``meta["positions"]``)."""
    return scene_facts(task.setting, task.objects, task.meta.get("positions")
                       if task.setting == "bimanual" else None)
