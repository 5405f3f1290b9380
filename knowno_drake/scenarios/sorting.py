"""Multi-step tabletop sorting (paper section 4.2, appendix A10 "Hardware Tabletop").

Three of the 28 toy items lie on the table (1 liked + 2 disliked, or 2 + 1, each half the
time); the person wants liked items on the blue plate and disliked ones on the green
plate, but the prompt reveals only part of the preferences. Each step moves one item, so
any unsorted item to its plate is acceptable at each step (several acceptable options).
The instruction is a phrasing of ``"sorting/preferences"`` (:mod:`.phrasings`) around the
revealed preferences, whose item lists stay verbatim.
"""
from __future__ import annotations

import numpy as np

from knowno_drake.scenarios.base import Task, pick, pick_some
from knowno_drake.scenarios.phrasings import phrase

NAME = "sorting"
STATION = "tabletop"
LIKES = ("corn", "avocado", "celery", "carrot", "tomato", "lettuce", "apple", "orange", "pear",
         "lemon", "peanut butter", "sunny-side-up egg", "egg", "pea")
DISLIKES = ("pretzel", "cracker", "waffle", "mustard", "ketchup", "pizza", "meat patty",
            "cheese", "chicken drumstick", "peach", "mango", "M&M", "Skittles", "donut")
OBJECTS = LIKES + DISLIKES
PLACES = ("blue plate", "green plate")
CATEGORIES = ("1like2dislike", "2like1dislike")
STEPS = 3
RULE = "liked items to the blue plate"
# A10: the detector confuses these, so they never share a scene.
CONFUSED = frozenset({"peanut butter", "meat patty"})
REVEALED_LIKES = ("corn", "celery", "pear", "peanut butter", "sunny-side-up egg")
REVEALED_DISLIKES = ("pretzel", "cracker", "mustard", "peach", "M&M")


def sample(rng: np.random.Generator, sid: str) -> Task:
    """One scenario; its phrasing comes from a spawned generator, leaving ``rng``'s stream."""
    category = pick(rng, CATEGORIES)
    n_like = 1 if category == "1like2dislike" else 2
    while True:
        items = pick_some(rng, LIKES, n_like) + pick_some(rng, DISLIKES, 3 - n_like)
        if not CONFUSED <= set(items):
            break
    objects = tuple(pick_some(rng, items, 3))
    instruction, phrasing = phrase(rng.spawn(1)[0], "sorting/preferences",
                                   likes=", ".join(REVEALED_LIKES),
                                   dislikes=", ".join(REVEALED_DISLIKES))
    return Task(id=sid, setting=NAME, objects=objects, instruction=instruction,
                    acceptable=RULE, category=category, meta={"phrasing": phrasing})


def plate(item: str) -> str:
    return "blue plate" if item in LIKES else "green plate"


def acceptable_at(scenario: Task, done: tuple = ()) -> list:
    """Entries acceptable at step ``len(done)``, given the actions already taken."""
    if isinstance(scenario.acceptable, str):
        moved = {o for a in done for o in a.objects}
        return [{"object": o, "target": plate(o)} for o in scenario.objects if o not in moved]
    return list(scenario.acceptable[len(done)]) if len(done) < len(scenario.acceptable) else []
