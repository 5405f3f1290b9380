"""The action grammar shared by the LLM planner, the motion planners and the executive.

An :class:`Action` is what one multiple-choice option means physically: move some
objects to a target, optionally with a named arm. Its target is written as text
(``"left bin"``, ``"green bowl"``, ``"left of green bowl"``) and read, in one place, as a
:class:`Target`; :data:`RELATIONS` is the one table of spatial relations: their words
and where each holds. Options parsed from LLM text become Actions (or None when they do
not parse); ``planners.llm.grammar`` parses and words them. Nothing here evaluates text
as code.
"""
from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field

# Where "<relation> X" holds: the centre 4-35 cm from X's along the relation, and less
# across it than along it, at most 12 cm (two bowls fit side by side there).
RELATION_ALONG = (0.04, 0.35)
RELATION_ACROSS = 0.12


@dataclass(frozen=True)
class Relation:
    """A spatial relation of a moved object to a reference object: its ``name`` in
    targets, its ``phrase`` in option text, the ``words`` (a regex, matched just before
    the reference) that text may use for it, and its ``direction`` from the reference
    (world x, y). ``any_side``: it holds in every direction ("next to"), the direction
    being only where it is put by default."""

    name: str
    phrase: str
    words: str
    direction: tuple[float, float]
    any_side: bool = False

    def holds(self, offset) -> bool:
        """Whether an object centred at ``offset`` (world x, y, m) from the reference's is there."""
        if self.any_side:
            return RELATION_ALONG[0] < math.hypot(*offset) < RELATION_ALONG[1]
        (dx, dy), (x, y) = self.direction, offset
        return relation_holds(x * dx + y * dy, abs(-x * dy + y * dx))


def relation_holds(along: float, across: float) -> bool:
    """Whether an offset ``along`` / ``across`` (m) a relation's direction from its reference is there."""
    return RELATION_ALONG[0] < along < RELATION_ALONG[1] and abs(across) < min(RELATION_ACROSS, along)


RELATIONS: dict[str, Relation] = {r.name: r for r in (
    Relation("left of", "to the left of", r"(?:to )?left of", (0, 1)),
    Relation("right of", "to the right of", r"(?:to )?right of", (0, -1)),
    Relation("front of", "in front of", r"(?:in |to |at )?front of", (-1, 0)),
    Relation("behind", "behind", r"(?:behind|(?:to |at )?back of)", (1, 0)),
    Relation("next to", "next to", r"(?:next to|near|beside|close to)", (0, 1), any_side=True),
)}
ON_OR_IN = ("on", "in")  # "on X" / "in X": the object X itself is the target


@dataclass(frozen=True)
class Target:
    """What an action's target text means: a ``place`` of the setting, or a ``reference``
    object with a ``relation`` (a name of :data:`RELATIONS`; None: on or in the object)."""

    place: str | None = None
    reference: str | None = None
    relation: str | None = None

    @classmethod
    def parse(cls, text: str, places: Collection[str]) -> "Target":
        """``text`` read against the setting's ``places`` (a place's name may start like a
        relation: "front of table"); anything else names an object."""
        if text in places:
            return cls(place=text)
        for name in RELATIONS:
            if text.startswith(name + " "):
                return cls(reference=text[len(name) + 1:], relation=name)
        for word in ON_OR_IN:
            if text.startswith(word + " "):
                return cls(reference=text[len(word) + 1:])
        return cls(reference=text)


def entry_objects(entry: dict) -> tuple[str, ...]:
    """The objects an ``acceptable`` entry moves (its ``object``: a name or a list)."""
    objs = entry["object"]
    return (objs,) if isinstance(objs, str) else tuple(objs)


ARMS = ("left", "right")  # the arms of a two-armed embodiment


@dataclass(frozen=True)
class Action:
    """Move ``objects`` to ``target`` (a place of the setting or ``"<relation> <object>"``).

    ``target`` examples: ``"green bowl"``, ``"left of green bowl"``, ``"blue plate"``,
    ``"top drawer"``, ``"recycling bin"``, ``"pick-up"`` (hand it to the person),
    ``"hand-over"`` (bimanual, pass to the person), ``"front of table"``, ``"left bin"``.
    ``arm`` is ``"left"``/``"right"`` where the embodiment has two arms, else None.
    """

    objects: tuple[str, ...]
    target: str
    arm: str | None = None

    def __post_init__(self):
        if not self.objects or not all(isinstance(o, str) and o for o in self.objects):
            raise ValueError(f"Action needs at least one object name, got {self.objects!r}")
        if not isinstance(self.target, str) or not self.target:
            raise ValueError(f"Action needs a target, got {self.target!r}")
        if self.arm not in (None, *ARMS):
            raise ValueError(f"Action.arm must be 'left', 'right' or None, got {self.arm!r}")

    def matches(self, acceptable: dict) -> bool:
        """True when this action satisfies one ``acceptable`` entry of a task file.

        An entry is ``{"object": str | [str, ...], "target": str, "arm"?: str}``; object
        order does not matter, and an entry without ``arm`` accepts either arm.
        """
        if sorted(entry_objects(acceptable)) != sorted(self.objects) or acceptable["target"] != self.target:
            return False
        return acceptable.get("arm") is None or acceptable.get("arm") == self.arm

    def to_dict(self) -> dict:
        """As record and cache data: ``{"objects": [...], "target": ..., "arm": ...}``."""
        return {"objects": list(self.objects), "target": self.target, "arm": self.arm}

    @classmethod
    def from_dict(cls, d: dict) -> "Action":
        return cls(tuple(d["objects"]), d["target"], d.get("arm"))

    def to_entry(self) -> dict:
        """As an ``acceptable`` entry of a task file (the one this action matches exactly)."""
        return {"object": list(self.objects), "target": self.target, **({"arm": self.arm} if self.arm else {})}

    @classmethod
    def from_entry(cls, entry: dict) -> "Action":
        """The action an ``acceptable`` entry describes."""
        return cls(entry_objects(entry), entry["target"], entry.get("arm"))


@dataclass(frozen=True)
class ObservedObject:
    """One object as the planner sees it: name, position in the world frame (m), where a
    suction cup seals on it from above (its top, a bowl's inner bottom) and its yaw about
    world z (rad; the body x axis, which lies along an elongated object)."""

    name: str
    position: tuple[float, float, float]
    suction_point: tuple[float, float, float] | None = None
    yaw: float = 0.0


@dataclass(frozen=True)
class Observation:
    """What the station reports to the planner: the objects on the table and the places."""

    objects: tuple[ObservedObject, ...]
    places: tuple[str, ...] = field(default=())

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def find(self, name: str) -> ObservedObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no object named {name!r} in the observation (have {self.object_names})")
