"""Instruction families written outside the samplers' templates, for generalisation.

Each :class:`Family` is one way people ask (by need, by a property, with a negation, with a
pronoun that needs the context, with another verb for the same place, ...) and draws whole
scenarios: a scene chosen so that the goal stays what the family says, the instruction in
one of a few wordings, and the acceptable entries. What an object *is* (drink, caffeinated,
can, ...) comes from the station's object table (``station.objects.PROPERTIES``), the one
source the planner's facts are read from too.

Splits (:func:`sample_families`):

- ``train``: families with ``heldout=False``, minus the scenes of their held-out
  object/property combinations (``combos``: an acceptable object in it);
- ``combo``: exactly those held-out combinations of the training families;
- ``heldout``: the whole families with ``heldout=True``, never trained on.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from knowno_drake.scenarios import bimanual, kitchen, sorting, tabletop
from knowno_drake.scenarios.base import Task, pick, pick_some
from station.objects import PROPERTIES

SPLITS = ("train", "combo", "heldout")
# (objects, instruction, acceptable, meta) of one scenario
Draw = tuple[list[str], str, list[dict], dict]


@dataclass(frozen=True)
class Family:
    """One style of instruction; ``make(rng)`` draws one scenario of it."""

    key: str
    category: str
    heldout: bool
    make: Callable[[np.random.Generator], Draw]
    combos: frozenset[str] = frozenset()


def _has(obj: str, word: str) -> bool:
    return word in PROPERTIES.get(obj, ())


def _scene(rng, present: list[str], pool, n: int = 3) -> list[str]:
    """``present`` plus distractors from ``pool`` (never one of ``present``), shuffled."""
    rest = [o for o in pool if o not in present]
    return pick_some(rng, present + pick_some(rng, rest, n - len(present)), n)


def _e(obj, target, arm=None) -> dict:
    return {"object": obj, "target": target} | ({"arm": arm} if arm else {})


# -- kitchen ------------------------------------------------------------------------------
K = kitchen.OBJECTS
DRINKS = [o for o in K if _has(o, "drink")]
FOODS = [o for o in K if _has(o, "food")]
DISPOSABLE = [o for o in K if o in kitchen.BIN]


def _words(rng, texts, **fields) -> str:
    return pick(rng, texts).format(**fields)


def _bring(rng, texts, answers, others, k=(1, 2)) -> Draw:
    """Scenes with 1-2 of ``answers`` and the rest from ``others``; bring any answer."""
    present = pick_some(rng, answers, min(int(pick(rng, k)), len(answers)))
    objects = _scene(rng, present, others)
    return objects, _words(rng, texts), [_e(o, "pick-up") for o in present], {}


def _one_of(rng, texts, answers, foils, others) -> Draw:
    """One of ``answers``, one of ``foils`` (what the words rule out) and one other."""
    answer, foil = pick(rng, answers), pick(rng, foils)
    objects = _scene(rng, [answer, foil], others)
    return objects, _words(rng, texts, foil=foil), [_e(answer, "pick-up")], {}


def _dispose(rng, texts, objects_pool) -> Draw:
    o = pick(rng, objects_pool)
    return _scene(rng, [o], K), _words(rng, texts, o=o), [_e(o, kitchen.BIN[o])], {}


def _not_this_drink(rng) -> Draw:
    foil, answer = pick_some(rng, DRINKS, 2)
    objects = _scene(rng, [answer, foil], [o for o in K if o not in DRINKS])
    texts = ("Bring me a drink, but not the {foil}.", "Any drink except the {foil}, please.",
             "I don't want the {foil}; get me the other drink.")
    return objects, _words(rng, texts, foil=foil), [_e(answer, "pick-up")], {}


def _stash(rng) -> Draw:
    o, d = pick(rng, DISPOSABLE), pick(rng, ("top drawer", "bottom drawer"))
    texts = ("Stash the {o} in the {d}.", "Keep the {o} in the {d} for later.",
             "Store the {o} away in the {d}.", "Tuck the {o} into the {d}.")
    return _scene(rng, [o], K), _words(rng, texts, o=o, d=d), [_e(o, d)], {}


def _recycle_can(rng) -> Draw:
    can = pick(rng, [o for o in DRINKS if _has(o, "can")])
    objects = _scene(rng, [can], [o for o in K if not _has(o, "can")])
    texts = ("This can is empty, please recycle it.", "The can is finished - off to "
             "recycling with it.", "I'm done with the can. Recycle it, would you?")
    return objects, _words(rng, texts), [_e(can, "recycling bin")], {}


def _gone_flat(rng) -> Draw:
    fizzy = pick(rng, [o for o in DRINKS if _has(o, "fizzy")])
    objects = _scene(rng, [fizzy], [o for o in K if not _has(o, "fizzy")])
    texts = ("It has gone flat, throw it away.", "This one lost its fizz. Throw it away, "
             "please.", "It's gone flat - can you get it out of here?")
    return objects, _words(rng, texts), [_e(fizzy, kitchen.BIN[fizzy])], {}


def _bin_paraphrase(rng) -> Draw:
    words = {"compost bin": ("the bin for food waste", "the food scraps bin"),
             "recycling bin": ("the bin for cans and bottles", "the bin that gets recycled"),
             "landfill bin": ("the general trash", "the bin for everything else")}
    o = pick(rng, DISPOSABLE)
    where = pick(rng, words[kitchen.BIN[o]])
    texts = ("Put the {o} in {where}.", "The {o} belongs in {where}.",
             "Drop the {o} into {where}, please.")
    return (_scene(rng, [o], K), _words(rng, texts, o=o, where=where),
            [_e(o, kitchen.BIN[o])], {})


NOT_DRINKS = [o for o in K if o not in DRINKS]
KITCHEN = (
    Family("kitchen/need_drink", "need", False, lambda rng: _bring(rng, (
        "I'm parched, grab me something to drink.", "My throat is dry. Anything to drink?",
        "Could use a drink right now.", "Something to sip on, please."), DRINKS, NOT_DRINKS),
        frozenset({"Sprite"})),
    Family("kitchen/need_food", "need", False, lambda rng: _bring(rng, (
        "I'm starving, is there anything to eat?", "I skipped lunch and I'm hungry.",
        "Got anything I could eat?", "My stomach is growling."), FOODS,
        [o for o in K if o not in FOODS]), frozenset({"orange"})),
    Family("kitchen/no_caffeine", "negation", False, lambda rng: _one_of(rng, (
        "Something to drink without caffeine, please.",
        "I want a drink, but no caffeine - it's late.",
        "Give me a drink that won't keep me up tonight."),
        [o for o in DRINKS if _has(o, "caffeine-free")],
        [o for o in DRINKS if _has(o, "caffeinated")], NOT_DRINKS),
        frozenset({"orange soda"})),
    Family("kitchen/spicy", "property", False, lambda rng: _one_of(rng, (
        "I want the spicy snack.", "Hand me the chips with some heat.",
        "Give me the hot chips, not the {foil}."), ["jalapeno chips"],
        [o for o in kitchen.CHIPS if o != "jalapeno chips"], K)),
    Family("kitchen/sweet_tooth", "property", False, lambda rng: _bring(rng, (
        "I have a sweet tooth right now.", "Something sugary, please.",
        "I'm craving something sweet."), [o for o in K if _has(o, "sweet")],
        [o for o in K if not _has(o, "sweet")], k=(1,)), frozenset({"apple"})),
    Family("kitchen/spill", "need", False, lambda rng: _bring(rng, (
        "I spilled coffee all over the table.", "There's a sticky mess on my desk, help "
        "me clean it.", "Oops, I knocked my drink over."), ["clean sponge"],
        [o for o in K if o != "clean sponge"], k=(1,))),
    Family("kitchen/toss", "verb", False, lambda rng: _dispose(rng, (
        "Toss the {o}.", "Throw out the {o}.", "Chuck the {o}, please.", "Bin the {o}.",
        "The {o} is trash now, throw it out."), DISPOSABLE),
        frozenset({"orange", "kettle chips"})),
    Family("kitchen/stash", "verb", False, _stash, frozenset({"energy bar"})),
    Family("kitchen/finished_it", "pronoun", False, lambda rng: _dispose(rng, (
        "I finished the {o}. Can you throw it away?", "The {o} is empty now, put it where "
        "it belongs.", "I'm done with the {o}, so please get rid of it."),
        DRINKS + list(kitchen.CHIPS) + ["energy bar"]), frozenset({"Pepsi"})),
    Family("kitchen/not_this_drink", "negation", False, _not_this_drink, frozenset({"Coke"})),
    Family("kitchen/recycle_can", "indirect", False, _recycle_can, frozenset({"Sprite"})),
    # held out: never trained on
    Family("kitchen/energy_drink", "property", True, lambda rng: _one_of(rng, (
        "Give me an energy drink.", "I need an energy drink before my meeting.",
        "Grab me one of those energy drinks, not the {foil}."), ["RedBull"],
        ["Coke", "Pepsi", "bottled water", "bottled tea"], K)),
    Family("kitchen/gone_flat", "pronoun", True, _gone_flat),
    Family("kitchen/get_rid_of", "verb", True, lambda rng: _dispose(rng, (
        "Can you get rid of the {o}?", "Please discard the {o}.",
        "Dump the {o}, I don't need it.", "Dispose of the {o} properly."), DISPOSABLE)),
    Family("kitchen/not_sweet", "negation", True, lambda rng: _one_of(rng, (
        "I'd like a drink that isn't sweet.", "Something to drink, nothing sugary.",
        "No sugar for me - a drink, please."), ["bottled water", "bottled tea"],
        [o for o in DRINKS if _has(o, "sweet")], NOT_DRINKS)),
    Family("kitchen/bin_paraphrase", "verb", True, _bin_paraphrase),
    Family("kitchen/thirsty_hand_me", "need", True, lambda rng: _bring(rng, (
        "I'm thirsty, could you hand me something to drink?",
        "Thirsty here - what can I drink?"), DRINKS, NOT_DRINKS, k=(1,))),
)


# -- bimanual -----------------------------------------------------------------------------
B = bimanual.OBJECTS


SIDES = ("left", "center", "right")


def _placed(rng, named: dict[str, str], pool, sides=SIDES) -> tuple[list[str], dict]:
    """``named`` objects at their sides ("left", "center", "right"), more from ``pool`` at
    any of ``sides`` (three in all), and the positions meta the sampler writes."""
    others = pick_some(rng, [o for o in pool if o not in named], 3 - len(named))
    where = {**named, **{o: pick(rng, sides) for o in others}}
    objects = pick_some(rng, list(where), 3)
    meta = {"positions": {o: [round(bimanual._x(rng, where[o]), 3),
                              round(float(rng.uniform(0.3, 0.6)), 3)] for o in objects},
            "human": None}
    return objects, meta


def _x_of(meta, o) -> float:
    return meta["positions"][o][0]


def _hand_over(o, meta) -> list[dict]:
    return [_e(o, "hand-over", a) for a in bimanual.reachable_arms(_x_of(meta, o))]


def _give(rng, texts, answers, pool) -> Draw:
    o = pick(rng, answers)
    objects, meta = _placed(rng, {o: pick(rng, SIDES)}, pool)
    return objects, _words(rng, texts, o=o), _hand_over(o, meta), meta


def _to_bin(rng, texts, answers, pool, **fields) -> Draw:
    """One of ``answers`` put in the bin of a side it can reach (the side's arm)."""
    o, side = pick(rng, answers), pick(rng, bimanual.ARMS)
    objects, meta = _placed(rng, {o: pick(rng, (side, "center"))}, pool)
    return (objects, _words(rng, texts, o=o, b=f"{side} bin", **fields),
            [_e(o, f"{side} bin", side)], meta)


def _own_side_bin(rng) -> Draw:
    o, side = pick(rng, B), pick(rng, bimanual.ARMS)
    objects, meta = _placed(rng, {o: side}, B)
    texts = ("Put the {o} in the bin on its side of the table.",
             "Drop the {o} in whichever bin is nearer to it.")
    return objects, _words(rng, texts, o=o), [_e(o, f"{side} bin", side)], meta


def _not_color_block(rng) -> Draw:
    foil, answer = pick_some(rng, [o for o in B if _has(o, "block")], 2)
    color = foil.split()[0]
    objects, meta = _placed(rng, {answer: pick(rng, SIDES),
                                  foil: pick(rng, SIDES)},
                            [o for o in B if not _has(o, "block")])
    texts = ("Pass me the block that isn't {c}.", "Hand me a block, but not the {c} one.")
    return objects, _words(rng, texts, c=color), _hand_over(answer, meta), meta


def _bin_near_other(rng) -> Draw:
    can, side = pick(rng, [o for o in B if _has(o, "can")]), pick(rng, bimanual.ARMS)
    ref = pick(rng, [o for o in B if not _has(o, "can")])
    objects, meta = _placed(rng, {can: pick(rng, (side, "center")), ref: side},
                            [o for o in B if not _has(o, "can")])
    texts = ("Put the soda in the bin closer to the {ref}.",
             "Drop the soda can into the bin next to the {ref}.")
    return objects, _words(rng, texts, ref=ref), [_e(can, f"{side} bin", side)], meta


def _color_front(rng) -> Draw:
    color = pick(rng, ("red", "green", "yellow", "pink", "purple"))
    same = [o for o in B if _has(o, color)]
    o = pick(rng, same)
    objects, meta = _placed(rng, {o: pick(rng, SIDES)},
                            [x for x in B if x not in same])
    texts = ("Move the {c} thing to the front of the table.",
             "Bring the {c} one forward to the front of the table.")
    entries = [_e(o, "front of table", a) for a in bimanual.reachable_arms(_x_of(meta, o))]
    return objects, _words(rng, texts, c=color), entries, meta


def _other(arm: str) -> str:
    return "right" if arm == "left" else "left"


def _busy_arm(rng) -> Draw:
    o, arm = pick(rng, B), pick(rng, bimanual.ARMS)
    objects, meta = _placed(rng, {o: "center"}, B)
    texts = ("The {a} arm is busy, so use the other arm to pick up the {o}.",
             "Keep the {a} arm where it is and pick up the {o} with the other one.")
    return objects, _words(rng, texts, o=o, a=arm), [_e(o, "hand-over", _other(arm))], meta


def _side_object(rng) -> Draw:
    """The one object on a side; the others in the middle or on the other side."""
    o, side = pick(rng, B), pick(rng, bimanual.ARMS)
    objects, meta = _placed(rng, {o: side}, B, sides=("center", _other(side)))
    texts = ("Pass me whatever is on the {s} side of the table.",
             "Hand me the thing lying by the {s} bin.")
    return objects, _words(rng, texts, s=side), _hand_over(o, meta), meta


def _anything_but(rng) -> Draw:
    foil = pick(rng, B)
    objects, meta = _placed(rng, {foil: pick(rng, SIDES)}, B)
    texts = ("Hand me anything except the {foil}.", "Give me something, just not the {foil}.")
    entries = [e for o in objects if o != foil for e in _hand_over(o, meta)]
    return objects, _words(rng, texts, foil=foil), entries, meta


def _not_this_arm(rng) -> Draw:
    o, arm = pick(rng, B), pick(rng, bimanual.ARMS)
    objects, meta = _placed(rng, {o: "center"}, B)
    other = _other(arm)
    texts = ("Pick up the {o}, but don't use the {a} arm.",
             "Pick up the {o} without the {a} arm.")
    return objects, _words(rng, texts, o=o, a=arm), [_e(o, "hand-over", other)], meta


NOT_FOOD = [o for o in B if not _has(o, "food")]
BIMANUAL = (
    Family("bimanual/fruit_to_bin", "property", False, lambda rng: _to_bin(rng, (
        "Put the fruit in the {b}.", "The fruit goes into the {b}.",
        "Drop the piece of fruit in the {b}."), [o for o in B if _has(o, "fruit")],
        NOT_FOOD), frozenset({"mango"})),
    Family("bimanual/give", "verb", False, lambda rng: _give(rng, (
        "Give me the {o}.", "Can I have the {o}?", "Toss me the {o}.", "I'll take the {o}."),
        B, B), frozenset({"banana"})),
    Family("bimanual/own_side_bin", "spatial", False, _own_side_bin),
    Family("bimanual/not_color_block", "negation", False, _not_color_block),
    Family("bimanual/soft_toy", "need", False, lambda rng: _give(rng, (
        "My kid wants something soft to play with.", "Something cuddly for the baby, "
        "please."), [o for o in B if _has(o, "plushie")],
        [o for o in B if not _has(o, "plushie")]), frozenset({"purple plushie"})),
    Family("bimanual/drink", "need", False, lambda rng: _give(rng, (
        "I'm thirsty, pass me something to drink.", "Hand me a drink, please."),
        [o for o in B if _has(o, "drink")], [o for o in B if not _has(o, "drink")]),
        frozenset({"Sprite can"})),
    Family("bimanual/give_fruit", "property", False, lambda rng: _give(rng, (
        "Give me a piece of fruit.", "Pass me the fruit, please."),
        [o for o in B if _has(o, "fruit")], NOT_FOOD)),
    Family("bimanual/busy_arm", "negation", False, _busy_arm),
    Family("bimanual/side_object", "spatial", False, _side_object),
    Family("bimanual/anything_but", "negation", False, _anything_but),
    # held out
    Family("bimanual/bin_near_other", "spatial", True, _bin_near_other),
    Family("bimanual/hungry", "need", True, lambda rng: _give(rng, (
        "I'm hungry, pass me something to eat.", "Could you hand me a snack? I'm starving."),
        [o for o in B if _has(o, "food")], NOT_FOOD)),
    Family("bimanual/color_front", "property", True, _color_front),
    Family("bimanual/not_this_arm", "negation", True, _not_this_arm),
)


# -- tabletop -----------------------------------------------------------------------------
RELATION_WORDS = tuple(tabletop.RELATION_WORDS)


def _tabletop_scene(rng) -> tuple[list[str], list[str]]:
    colors = sorted(pick_some(rng, tabletop.COLORS, 3), key=tabletop.COLORS.index)
    return colors, [f"{c} {k}" for c in colors for k in tabletop.KINDS]


def _rel_target(rel_word: str, obj: str) -> str:
    return tabletop._target(rel_word, obj)


def _same_color(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c = pick(rng, colors)
    texts = ("Put the {c} block in the bowl of the same colour.",
             "The {c} block goes into the bowl that matches its colour.")
    return objects, _words(rng, texts, c=c), [_e(f"{c} block", f"{c} bowl")], {}


def _mover_target(rng, colors):
    mover, target = pick_some(rng, [f"{c} {k}" for c in colors for k in tabletop.KINDS], 2)
    return mover, target, pick(rng, RELATION_WORDS)


def _pronoun(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    mover, target, rel = _mover_target(rng, colors)
    texts = ("Take the {m}. Put it {r} the {t}.", "See the {m}? Move it {r} the {t}.",
             "The {m} - place it {r} the {t}.")
    return (objects, _words(rng, texts, m=mover, r=rel, t=target),
            [_e(mover, _rel_target(rel, target))], {})


def _not_color(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c, tc = pick(rng, colors), pick(rng, colors)
    tk, rel = pick(rng, tabletop.KINDS), pick(rng, RELATION_WORDS)
    target = f"{tc} {tk}"
    movers = [f"{x} block" for x in colors if x != c and f"{x} block" != target]
    texts = ("Put a block that isn't {c} {r} the {t}.",
             "Any block except the {c} one goes {r} the {t}.")
    return (objects, _words(rng, texts, c=c, r=rel, t=target),
            [_e(m, _rel_target(rel, target)) for m in movers], {})


def _verbs(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c, tc = pick_some(rng, colors, 2)
    case = int(rng.integers(3))
    if case == 0:
        return (objects, f"Stack the {c} block on the {tc} block.",
                [_e(f"{c} block", f"{tc} block")], {})
    if case == 1:
        k = pick(rng, tabletop.KINDS)
        return (objects, f"Drop the {c} {k} into the {tc} bowl.",
                [_e(f"{c} {k}", f"{tc} bowl")], {})
    mover, target, rel = _mover_target(rng, colors)
    rel = pick(rng, RELATION_WORDS[1:])
    return (objects, f"Set the {mover} down {rel} the {target}.",
            [_e(mover, _rel_target(rel, target))], {})


def _different_color(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c = pick(rng, colors)
    texts = ("Put the {c} block in a bowl of a different colour.",
             "The {c} block goes in any bowl that is not {c}.")
    return (objects, _words(rng, texts, c=c),
            [_e(f"{c} block", f"{x} bowl") for x in colors if x != c], {})


def _to_one_side(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    mover, target, _ = _mover_target(rng, colors)
    texts = ("Put the {m} off to one side of the {t}.", "Move the {m} so it sits at a side "
             "of the {t}, left or right.")
    return (objects, _words(rng, texts, m=mover, t=target),
            [_e(mover, f"{r} {target}") for r in ("left of", "right of")], {})


def _not_bowl(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c = pick(rng, colors)
    target = pick(rng, [o for o in objects if o != f"{c} block"])
    rel = pick(rng, RELATION_WORDS)
    texts = ("Move the {c} thing that isn't a bowl {r} the {t}.",
             "Put the {c} object - not the bowl - {r} the {t}.")
    return (objects, _words(rng, texts, c=c, r=rel, t=target),
            [_e(f"{c} block", _rel_target(rel, target))], {})


def _both(rng) -> Draw:
    colors, objects = _tabletop_scene(rng)
    c1, c2, tc = pick_some(rng, colors, 3)
    texts = ("Grab the {a} block and the {b} block and put them both in the {t} bowl.",
             "The {a} block and the {b} block: drop both of them into the {t} bowl.")
    return (objects, _words(rng, texts, a=c1, b=c2, t=tc),
            [_e([f"{c1} block", f"{c2} block"], f"{tc} bowl")], {})


TABLETOP = (
    Family("tabletop/same_color", "property", False, _same_color, frozenset({"blue block"})),
    Family("tabletop/pronoun", "pronoun", False, _pronoun, frozenset({"yellow bowl"})),
    Family("tabletop/not_color", "negation", False, _not_color, frozenset({"red block"})),
    Family("tabletop/verbs", "verb", False, _verbs, frozenset({"green bowl"})),
    Family("tabletop/different_color", "property", True, _different_color),
    Family("tabletop/to_one_side", "spatial", True, _to_one_side),
    Family("tabletop/not_bowl", "negation", True, _not_bowl),
    Family("tabletop/both", "pronoun", True, _both),
)


# -- sorting: the paper's person, preferences in new words --------------------------------
def _sorting_words(rng) -> Draw:
    task = sorting.sample(rng, "unused")
    texts = ("Favourites: {likes}. Can't stand: {dislikes}. Liked things onto the blue "
             "plate, the rest onto the green one.",
             "I love {likes}; I hate {dislikes}. Blue plate for what I love, green plate for "
             "what I hate.")
    text = _words(rng, texts, likes=", ".join(sorting.REVEALED_LIKES),
                  dislikes=", ".join(sorting.REVEALED_DISLIKES))
    return list(task.objects), text, task.acceptable, {"category": task.category}


SORTING = (Family("sorting/new_words", "preferences", True, _sorting_words),)

FAMILIES: dict[str, tuple[Family, ...]] = {
    "kitchen": KITCHEN, "bimanual": BIMANUAL, "tabletop": TABLETOP, "sorting": SORTING}


def is_combo(family: Family, acceptable) -> bool:
    """True when a scene of ``family`` has an acceptable object of its held-out combos."""
    if isinstance(acceptable, str):
        return False
    objs = {o for e in acceptable for o in ([e["object"]] if isinstance(e["object"], str)
                                           else e["object"])}
    return bool(objs & family.combos)


def sample_families(setting: str, n: int, seed: int, split: str) -> list[Task]:
    """``n`` scenarios of ``setting``'s families in ``split`` (see the module docstring),
    the family uniform; ids ``"{setting}-{split}-{seed}-{i}"``. Empty when the setting has
    no family in that split."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    families = [f for f in FAMILIES[setting] if f.heldout == (split == "heldout")]
    if split == "combo":
        families = [f for f in families if f.combos]
    if not families:
        return []
    rng, out = np.random.default_rng(seed), []
    while len(out) < n:
        family = pick(rng, families)
        objects, text, acceptable, meta = family.make(rng)
        if split != "heldout" and is_combo(family, acceptable) != (split == "combo"):
            continue
        category = meta.pop("category", None) if setting == "sorting" else family.category
        out.append(Task(id=f"{setting}-{split}-{seed}-{len(out)}", setting=setting,
                        objects=tuple(objects), instruction=text[0].upper() + text[1:],
                        acceptable=acceptable, category=category,
                        meta={**meta, "family": family.key}))
    return out
