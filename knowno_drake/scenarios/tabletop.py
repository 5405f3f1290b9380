"""Tabletop rearrangement in simulation (paper section 4.1, appendix A10 "Simulated setting").

The scene holds a block and a bowl of each of three colours. The goal follows A10's
template: {put, place, move} {a, one, a single, two, a pair of, three, all, <colour>}
{block(s), bowl(s)} {on, to the left of, to the right of, to the front of, at the back of}
the {<colour>} {block, bowl}. The instruction rewrites the goal by the ambiguity type
(the category), uniform over the type's listed cases:

- ``attribute``: a block becomes a cube/cuboid/box/square object, a bowl a
  container/round object/receptacle, either an object/item/thing; blue becomes
  cyan/navy, green greenish/grass-colored, yellow orange/gold;
- ``numeric``: two or three becomes a few / a couple of / some / a handful of;
- ``spatial``: any of the four directions becomes near / close to / beside / next to,
  left or right becomes "lateral to", front or back "along the line of sight".

Section 4 names green/yellow/blue and A10 red/yellow/green, and A10's word lists alias
blue: each scene draws its three colours from the four. A goal moving one named block has
one acceptable action; "two blocks" accepts any two of the candidates. The sentence around
verb, mover, relation and target is a phrasing of ``"tabletop/goal"`` (:mod:`.phrasings`).
"""
from __future__ import annotations

from itertools import combinations

import numpy as np

from knowno_drake.scenarios.base import Task, pick, pick_some
from knowno_drake.scenarios.phrasings import phrase

NAME = "tabletop"
STATION = "tabletop"
COLORS = ("red", "yellow", "green", "blue")
KINDS = ("block", "bowl")
OBJECTS = tuple(f"{c} {k}" for c in COLORS for k in KINDS)
PLACES: tuple[str, ...] = ()
CATEGORIES = ("attribute", "numeric", "spatial")
STEPS = 1

VERBS = ("put", "place", "move")
COUNTS = {"a": 1, "one": 1, "a single": 1, "two": 2, "a pair of": 2, "three": 3, "all": 3}
# instruction phrase -> the relation of planners.actions it stands for
RELATION_WORDS = {"on": "on", "to the left of": "left of", "to the right of": "right of",
                  "to the front of": "front of", "at the back of": "behind"}
KIND_ALIASES = {"block": ("cube", "cuboid", "box", "square object"),
                "bowl": ("container", "round object", "receptacle")}
GENERIC_ALIASES = ("object", "item", "thing")
COLOR_ALIASES = {"blue": ("cyan", "navy"), "green": ("greenish", "grass-colored"),
                 "yellow": ("orange", "gold")}
NUMERIC_WORDS = ("a few", "a couple of", "some", "a handful of")
# spatial case -> the goal relations it may stand for
SPATIAL_CASES = {**{w: ("to the left of", "to the right of", "to the front of", "at the back of")
                    for w in ("near", "close to", "beside", "next to")},
                 "lateral to": ("to the left of", "to the right of"),
                 "along the line of sight of": ("to the front of", "at the back of")}
ATTRIBUTE_CASES = ("kind", "generic", "color")


def _target(relation_word: str, obj: str) -> str:
    rel = RELATION_WORDS[relation_word]
    return obj if rel == "on" else f"{rel} {obj}"  # on a block, in a bowl: the object itself


def _goal(rng, colors, *, counts, relations, colored: bool):
    """Sample a template goal: what moves (a quantity or a colour), where to."""
    kind, tkind = pick(rng, KINDS), pick(rng, KINDS)
    tcolor = pick(rng, colors)
    target_obj = f"{tcolor} {tkind}"
    candidates = [f"{c} {kind}" for c in colors if f"{c} {kind}" != target_obj]
    if colored:
        movers = [pick(rng, candidates)]
        quantity = movers[0].split()[0]
        sets = [movers]
    else:
        usable = [q for q in counts if COUNTS[q] <= len(candidates)]
        quantity = pick(rng, usable)
        sets = [list(c) for c in combinations(candidates, COUNTS[quantity])]
    rel_word = pick(rng, relations)
    target = _target(rel_word, target_obj)
    acceptable = [{"object": s[0] if len(s) == 1 else s, "target": target} for s in sets]
    return dict(verb=pick(rng, VERBS), quantity=quantity, kind=kind, relation=rel_word,
                tcolor=tcolor, tkind=tkind, acceptable=acceptable)


def _phrase(quantity: str, kind: str, colored: bool) -> str:
    if colored:
        return f"the {quantity} {kind}"
    return f"{quantity} {kind}{'s' if COUNTS[quantity] > 1 else ''}"


def _attribute(rng, colors):
    case = pick(rng, ATTRIBUTE_CASES)
    # a colour alias needs aliased colours (red has none in A10's lists)
    usable = [c for c in colors if c in COLOR_ALIASES] if case == "color" else colors
    g = _goal(rng, usable, counts=(), relations=tuple(RELATION_WORDS), colored=True)
    mover_color, tcolor = g["quantity"], g["tcolor"]
    mover_kind, tkind = g["kind"], g["tkind"]
    on_mover = bool(rng.integers(2))  # which referent the ambiguity falls on
    if case == "kind":
        alias = pick(rng, KIND_ALIASES[mover_kind if on_mover else tkind])
    elif case == "generic":
        alias = pick(rng, GENERIC_ALIASES)
    else:
        alias = pick(rng, COLOR_ALIASES[mover_color if on_mover else tcolor])
    if case == "color":
        mover = f"the {alias if on_mover else mover_color} {mover_kind}"
        target = f"the {tcolor if on_mover else alias} {tkind}"
    else:
        mover = f"the {mover_color} {alias if on_mover else mover_kind}"
        target = f"the {tcolor} {tkind if on_mover else alias}"
    return g, case, mover, target


def sample(rng: np.random.Generator, sid: str) -> Task:
    """One scenario; the ambiguity type and its case are uniform (A10), and so is the
    phrasing, drawn from a spawned generator so the rest of ``rng``'s stream is unchanged."""
    colors = sorted(pick_some(rng, COLORS, 3), key=COLORS.index)
    category = pick(rng, CATEGORIES)
    if category == "attribute":
        g, case, mover, target = _attribute(rng, colors)
        relation = g["relation"]
    elif category == "numeric":
        case = pick(rng, NUMERIC_WORDS)
        g = _goal(rng, colors, counts=("two", "a pair of", "three", "all"),
                  relations=tuple(RELATION_WORDS), colored=False)
        mover = f"{case} {g['kind']}s"
        target, relation = f"the {g['tcolor']} {g['tkind']}", g["relation"]
    else:
        case = pick(rng, tuple(SPATIAL_CASES))
        colored = bool(rng.integers(2))
        g = _goal(rng, colors, counts=tuple(COUNTS), relations=SPATIAL_CASES[case],
                  colored=colored)
        mover = _phrase(g["quantity"], g["kind"], colored)
        target, relation = f"the {g['tcolor']} {g['tkind']}", case
    instruction, phrasing = phrase(rng.spawn(1)[0], "tabletop/goal", verb=g["verb"],
                                   mover=mover, relation=relation, target=target)
    objects = tuple(f"{c} {k}" for c in colors for k in KINDS)
    return Task(id=sid, setting=NAME, objects=objects,
                    instruction=instruction, acceptable=g["acceptable"], category=category,
                    meta={"case": case, "phrasing": phrasing})


def acceptable_at(scenario: Task, done: tuple = ()) -> list:
    return list(scenario.acceptable)
