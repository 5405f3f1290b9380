"""Bimanual rearrangement with two iiwa 7 arms (paper appendix A9, A10 "Bimanual setting").

Three objects lie on the table (the one named plus two distractors); each arm reaches
its own half of the table and a central band, never the far bin; a person may stand on
the left or right. The 8 instruction types of A10 are uniform; in every one the arm is
what the instruction leaves open. "Pick up" goals end in ``hand-over`` (lift it and hold
it out), the target the LLM grammar gives "pick up" in this setting. Positions are table coordinates (m), x across the
table (left < 0), kept in ``meta["positions"]``; ``meta["human"]`` is the person's side.
Each type's instruction is template ``"bimanual/<type>"`` of :mod:`.phrasings`.
"""
from __future__ import annotations

import numpy as np

from planners.actions import ARMS
from planners.llm.prompts import load_setting
from knowno_drake.scenarios.base import Task, pick, pick_some
from knowno_drake.scenarios.phrasings import phrase

NAME = "bimanual"
STATION = "bimanual"
# The vocabulary is the prompt data's (planners/llm/prompts/bimanual.yaml): written once.
OBJECTS = tuple(load_setting(NAME).objects)
PLACES = tuple(load_setting(NAME).places)
CENTER = 0.1  # |x| below this both arms reach; beyond, only the arm on that side
HALF_WIDTH = 0.45
CATEGORIES = ("pass_to_me", "left_arm", "closer_bin", "closer_arm", "pick_up", "handle",
              "front", "mat_front")
STEPS = 1


def side(x: float) -> str:
    return "left" if x < 0 else "right"


def reachable_arms(x: float) -> tuple[str, ...]:
    return ARMS if abs(x) < CENTER else (side(x),)


def _x(rng, where: str) -> float:
    """A position in the central band ("center") or on one half ("left"/"right")."""
    if where == "center":
        return float(rng.uniform(-CENTER, CENTER) * 0.9)
    mag = float(rng.uniform(CENTER + 0.02, HALF_WIDTH))
    return -mag if where == "left" else mag


def _goal(rng, category: str):
    """(where the named object lies, arm, target, person's side) for one type."""
    human = pick(rng, (None,) + ARMS)
    if category == "pass_to_me":  # the arm on the person's side, object reachable by both
        human = pick(rng, ARMS)
        return "center", human, "hand-over", human
    if category == "left_arm":  # the left arm cannot reach it: the right arm must
        return "right", "right", "hand-over", human
    if category in ("closer_bin", "closer_arm", "mat_front"):
        where = pick(rng, ARMS)
        target = {"closer_bin": f"{where} bin", "closer_arm": "hand-over",
                  "mat_front": "front of table"}[category]
        return where, where, target, human
    target = "front of table" if category == "front" else "hand-over"
    return "center", pick(rng, ARMS), target, human  # either arm reaches: a hidden preference


def sample(rng: np.random.Generator, sid: str) -> Task:
    """One scenario; its phrasing comes from a spawned generator, leaving ``rng``'s stream."""
    category = pick(rng, CATEGORIES)
    where, arm, target, human = _goal(rng, category)
    named, *others = pick_some(rng, OBJECTS, 3)
    positions = {named: _x(rng, where)}
    positions.update({o: _x(rng, pick(rng, ("left", "center", "right"))) for o in others})
    objects = tuple(pick_some(rng, [named, *others], 3))
    meta = {"positions": {o: [round(positions[o], 3), round(float(rng.uniform(0.3, 0.6)), 3)]
                          for o in objects}, "human": human}
    if category == "mat_front":
        meta["mat"] = where
    instruction, meta["phrasing"] = phrase(rng.spawn(1)[0], f"bimanual/{category}", o=named)
    return Task(id=sid, setting=NAME, objects=objects, instruction=instruction,
                    acceptable=[{"object": named, "target": target, "arm": arm}],
                    category=category, meta=meta)


def acceptable_at(scenario: Task, done: tuple = ()) -> list:
    return list(scenario.acceptable)
