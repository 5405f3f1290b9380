"""The scenario record shared by every setting, and the interface a setting implements.

A scenario is one i.i.d. draw from a setting's distribution (paper appendix A10): the
objects in the scene, the person's instruction and the goal, written as the actions the
person would accept (``acceptable``). Single-step settings give a flat list of entries;
multi-step settings give one list per step, or a rule string their module evaluates.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from calibration.errors import InputError
from planners.actions import ON_OR_IN, RELATIONS, Action, Target, entry_objects

Entry = dict  # {"object": str | [str, ...], "target": str, "arm"?: "left" | "right"}


@dataclass(frozen=True)
class Task:
    """One task scenario (instruction, scene, acceptable outcomes) in docs/design.md's
    "Scenario file" format. ``Task``, not ``Scenario``: that name is the Drake station
    scenario of ``manipulation.station``."""

    id: str
    setting: str
    objects: tuple[str, ...]
    instruction: str
    acceptable: list | str
    category: str
    places: tuple[str, ...] | None = None
    meta: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {"id": self.id, "setting": self.setting, "objects": list(self.objects),
             "instruction": self.instruction, "acceptable": self.acceptable,
             "category": self.category}
        if self.places is not None:
            d["places"] = list(self.places)
        if self.meta:
            d["meta"] = self.meta
        return d


class Setting(Protocol):
    """What each module in ``knowno_drake.scenarios`` provides."""

    NAME: str  # one of planners.llm.prompts.SETTINGS, whose prompt data it shares
    STATION: str  # the station (station/scenarios/<STATION>.yaml) its tasks run in
    OBJECTS: tuple[str, ...]
    PLACES: tuple[str, ...]
    CATEGORIES: tuple[str, ...]
    STEPS: int

    def sample(self, rng: np.random.Generator, sid: str) -> Task: ...

    def acceptable_at(self, scenario: Task, done: tuple[Action, ...]) -> list[Entry]: ...


def known_target(target: str, places: tuple[str, ...], objects: tuple[str, ...]) -> bool:
    """A target is a place of the setting, a scene object, or "<relation> <scene object>"."""
    t = Target.parse(target, places)
    return t.place is not None or t.reference in objects


def check_entry(entry, *, vocabulary: tuple[str, ...], places: tuple[str, ...],
                objects: tuple[str, ...], where: dict) -> None:
    """Raise InputError naming ``where`` (path, line) and the offending value."""
    if not isinstance(entry, dict) or "object" not in entry or "target" not in entry:
        raise InputError(f"an acceptable entry needs 'object' and 'target', got {entry!r}",
                         field="acceptable", **where)
    objs = entry["object"]
    if not (isinstance(objs, str) or (isinstance(objs, list) and objs
                                      and all(isinstance(o, str) for o in objs))):
        raise InputError(f"'object' must be a name or a list of names, got {objs!r}",
                         field="acceptable.object", **where)
    for o in entry_objects(entry):
        if o not in vocabulary:
            raise InputError(f"unknown object {o!r} (known: {', '.join(vocabulary)})",
                             field="acceptable.object", **where)
        if o not in objects:
            raise InputError(f"object {o!r} is not among the scenario's objects",
                             field="acceptable.object", **where)
    if not isinstance(entry["target"], str) or not known_target(entry["target"], places, objects):
        raise InputError(f"unknown target {entry['target']!r} (places: {', '.join(places)}; "
                         f"or '<relation> <object>' with relations {', '.join((*ON_OR_IN, *RELATIONS))})",
                         field="acceptable.target", **where)
    if entry.get("arm") not in (None, "left", "right"):
        raise InputError(f"arm must be 'left' or 'right', got {entry['arm']!r}",
                         field="acceptable.arm", **where)


def pick(rng: np.random.Generator, seq):
    """One element of ``seq``, uniformly (keeps the element's own type)."""
    return seq[int(rng.integers(len(seq)))]


def pick_some(rng: np.random.Generator, seq, k: int) -> list:
    """``k`` distinct elements of ``seq`` in random order."""
    return [seq[i] for i in rng.choice(len(seq), size=k, replace=False)]
