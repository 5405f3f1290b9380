"""The action grammar shared by the LLM planner, the motion planners and the executive.

An :class:`Action` is what one multiple-choice option means physically: move some
objects to a target, optionally with a named arm. Options parsed from LLM text become
Actions (or None when they do not parse); ``planners.llm.grammar`` parses and words
them. Nothing here evaluates text as code.
"""
from __future__ import annotations

from dataclasses import dataclass, field

# Spatial relations a target may carry, as written in instructions ("left of the green bowl").
RELATIONS = ("on", "in", "left of", "right of", "front of", "behind", "next to")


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
        if self.arm not in (None, "left", "right"):
            raise ValueError(f"Action.arm must be 'left', 'right' or None, got {self.arm!r}")

    def matches(self, acceptable: dict) -> bool:
        """True when this action satisfies one ``acceptable`` entry of a scenario file.

        An entry is ``{"object": str | [str, ...], "target": str, "arm"?: str}``; object
        order does not matter, and an entry without ``arm`` accepts either arm.
        """
        objs = acceptable["object"]
        objs = (objs,) if isinstance(objs, str) else tuple(objs)
        if sorted(objs) != sorted(self.objects) or acceptable["target"] != self.target:
            return False
        return acceptable.get("arm") is None or acceptable.get("arm") == self.arm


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
