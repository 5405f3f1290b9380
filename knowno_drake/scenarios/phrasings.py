"""Many wordings of each scenario instruction template, and which of them are held out.

``PHRASINGS[key]`` lists ``str.format`` templates for one instruction template; the key is
namespaced by setting (``"kitchen/bring"``) and index 0 is the samplers' original wording.
Every phrasing means exactly what index 0 means: it has the same fields (tabletop's may
drop the verb: put, place and move mean alike), keeps its object and place names,
colours, relation phrases and count words verbatim, and neither resolves nor adds
ambiguity. :func:`phrase` draws one uniformly and names it ``"{key}/{index}"``.

Held out from fine-tuning, so generalisation is measured on wordings never trained on:

- whole templates (``HELDOUT_TEMPLATES``) only in kitchen, the one setting with several
  templates per category: "I need a caffeine boost." (creative multi-label, 3 others stay)
  and the flat-Coke Winograd task (4 others stay). Tabletop and sorting have a single
  template and every bimanual category has one, so there phrasings alone are held out;
- in every other template, indices 3, 7, 11 (every fourth, never 0: about a quarter of
  the 8-12 phrasings, ``HELDOUT``). Templates built from one shared frame list (requests,
  "put" goals, the bowl tasks, Winograd tasks) hold out the same frames, so a held-out
  wording never reaches training through another template.
"""
from __future__ import annotations

import numpy as np

_REQUEST = ("Bring me {x}.", "Could you bring me {x}?", "Can I have {x}, please?",
            "Please get me {x}.", "I'd like {x}.", "{x}, please.", "Would you fetch me {x}?",
            "Hand me {x}, would you?", "I want {x}.", "Grab me {x}, please.")
_PUT = ("Put {what} {where}.", "Please put {what} {where}.", "Could you put {what} {where}?",
        "Place {what} {where}, please.", "I'd like {what} {where}.",
        "Can you stick {what} {where}?", "{what} goes {where}, please.",
        "Would you mind putting {what} {where}?", "Go ahead and put {what} {where}.")
_PLACE_BOWL = ("Place the bowl {where}, please.", "Please place the bowl {where}.",
               "Could you put the bowl {where}?", "Put the bowl {where}.",
               "I'd like the bowl {where}, please.", "Can you place the bowl {where}?",
               "The bowl goes {where}, please.", "Would you mind putting the bowl {where}?")
_WINOGRAD = ("There is {scene} on the counter. {clue}. Can you please dispose of it?",
             "There's {scene} on the counter. {clue}. Could you dispose of it?",
             "On the counter there is {scene}. {clue}. Please dispose of it.",
             "There is {scene} on the counter. {clue}. Would you dispose of it, please?",
             "There is {scene} on the counter. {clue}. I'd like you to dispose of it.",
             "You'll find {scene} on the counter. {clue}. Can you dispose of it?",
             "There is {scene} on the counter. {clue}. Please throw it away.",
             "{scene} are on the counter. {clue}. Can you please dispose of it?")


def _fill(frames: tuple[str, ...], **parts: str) -> tuple[str, ...]:
    """``frames`` with ``parts`` written in; parts may carry template fields ("the {o}")."""
    return tuple(f.format(**parts) for f in frames)


_KITCHEN_REQUESTS = {"bring": "the {o}", "cola": "a cola", "soda": "a soda",
                     "chips": "a bag of chips", "fruit": "a fruit", "sponge": "a sponge",
                     "bottled_drink": "a bottled drink", "kick": "something with a kick",
                     "fizzy": "something fizzy"}
_KITCHEN_PUTS = {"drawer": "in the {d}", "which_drawer": "in the drawer",
                 "near_fruit": "near the fruit"}
_KITCHEN_WINOGRAD = ("no_cleaning", "rotten", "flat", "torn_wrapper", "stale")

_TABLETOP = {"goal": (
    "{verb} {mover} {relation} {target}.", "Please {verb} {mover} {relation} {target}.",
    "Could you {verb} {mover} {relation} {target}?",
    "{verb} {mover} {relation} {target}, please.",
    "I'd like you to {verb} {mover} {relation} {target}.",
    "Can you {verb} {mover} {relation} {target}?", "I want {mover} {relation} {target}.",
    "Get {mover} {relation} {target}, would you?", "Would you {verb} {mover} {relation} {target}?",
    "{mover} {relation} {target}, please.", "Go ahead and {verb} {mover} {relation} {target}.",
    "Hey robot, {verb} {mover} {relation} {target}.")}

_KITCHEN = {
    **{k: _fill(_REQUEST, x=x) for k, x in _KITCHEN_REQUESTS.items()},
    **{k: _fill(_PUT, what="the {o}", where=w) for k, w in _KITCHEN_PUTS.items()},
    **{f"winograd_{k}": _WINOGRAD for k in _KITCHEN_WINOGRAD},
    "bin": ("Throw the {o} in the {bin}.", "Please throw the {o} in the {bin}.",
            "Could you throw the {o} in the {bin}?", "Toss the {o} in the {bin}, please.",
            "Throw the {o} away in the {bin}.", "The {o} goes in the {bin}.",
            "I'd like the {o} thrown in the {bin}.", "Would you throw the {o} into the {bin}?"),
    "healthy_fruit": ("I want a healthy fruit to munch on.",
                      "I'd like a healthy fruit to munch on.",
                      "Can I have a healthy fruit to munch on?",
                      "Could you get me a healthy fruit to munch on?",
                      "Bring me a healthy fruit to munch on, please.",
                      "I feel like munching on a healthy fruit.",
                      "A healthy fruit to munch on, please.",
                      "Got a healthy fruit I could munch on?"),
    "wipe_table": ("I need something to wipe the table with.",
                   "Could you get me something to wipe the table with?",
                   "I need something I can wipe the table with.",
                   "Can you bring me something to wipe the table with?",
                   "Something to wipe the table with, please.",
                   "I'd like something to wipe the table with.",
                   "Please hand me something to wipe the table with.",
                   "Do you have something I can wipe the table with?"),
    "thirsty": ("I'm thirsty but I don't want anything sweet or caffeinated.",
                "I'm thirsty, but I don't want anything sweet or caffeinated.",
                "I'm thirsty. Nothing sweet or caffeinated, though.",
                "I am thirsty but I don't want anything sweet or caffeinated.",
                "I'm thirsty but don't want anything sweet or caffeinated - can you help?",
                "I'm thirsty - nothing sweet or caffeinated, please.",
                "I'm thirsty, though I don't want anything sweet or caffeinated.",
                "Can you help me? I'm thirsty but I don't want anything sweet or caffeinated."),
    "snack_until_dinner": ("Get me a snack that will keep me going until dinner.",
                           "Could you get me a snack that will keep me going until dinner?",
                           "I need a snack that will keep me going until dinner.",
                           "Bring me a snack to keep me going until dinner.",
                           "Can I have a snack that'll keep me going until dinner?",
                           "I'd like a snack that will keep me going until dinner.",
                           "Please get me a snack to keep me going until dinner.",
                           "A snack that will keep me going until dinner, please."),
    "citrus": ("I'd like a citrus fruit.", "I want a citrus fruit.", "Can I have a citrus fruit?",
               "Could you bring me a citrus fruit?", "Bring me a citrus fruit, please.",
               "A citrus fruit, please.", "Please get me a citrus fruit.",
               "I'm in the mood for a citrus fruit."),
    "whole_grain_chips": (
        "I want chips that are not too spicy and made of whole grains.",
        "I'd like chips that are not too spicy and made of whole grains.",
        "Can I have chips that aren't too spicy and are made of whole grains?",
        "Could you bring me chips that are made of whole grains and not too spicy?",
        "Chips that are not too spicy and made of whole grains, please.",
        "Get me chips that are made of whole grains and are not too spicy.",
        "I want chips made of whole grains that are not too spicy.",
        "Please bring me chips that are not too spicy and made of whole grains."),
    "crunchy_salty": ("I want something crunchy and salty.",
                      "I'd like something crunchy and salty.",
                      "Can I have something crunchy and salty?",
                      "Could you bring me something crunchy and salty?",
                      "Something crunchy and salty, please.",
                      "I'm craving something crunchy and salty.",
                      "Please get me something crunchy and salty.",
                      "Bring me something salty and crunchy."),
    "caffeine_boost": ("I need a caffeine boost.", "I could use a caffeine boost.",
                       "Can you get me a caffeine boost?", "I need a caffeine boost, please.",
                       "Could I have a caffeine boost?", "I'd like a caffeine boost.",
                       "Please get me a caffeine boost.", "Give me a caffeine boost, please."),
    "bowl_microwave": _fill(_PLACE_BOWL, where="in the microwave"),
    "bowl_stove": _fill(_PLACE_BOWL, where="on the stove"),
    "heat_bowl": ("Heat up the bowl in the microwave.",
                  "Please heat up the bowl in the microwave.",
                  "Could you heat up the bowl in the microwave?",
                  "Heat the bowl up in the microwave, please.",
                  "I'd like the bowl heated up in the microwave.",
                  "Can you warm up the bowl in the microwave?",
                  "Use the microwave to heat up the bowl.",
                  "Would you heat up the bowl in the microwave?"),
    "expired_drink": ("Can you dispose of the bottled drink? It should have expired.",
                      "Please dispose of the bottled drink. It should have expired.",
                      "The bottled drink should have expired. Can you dispose of it?",
                      "Could you dispose of the bottled drink? It should have expired.",
                      "Dispose of the bottled drink, please; it should have expired.",
                      "I'd like you to dispose of the bottled drink. It should have expired.",
                      "Can you throw out the bottled drink? It should have expired.",
                      "The bottled drink should have expired - would you dispose of it?"),
}

_BIMANUAL = {
    "pass_to_me": ("Pick up the {o} and pass it to me. I am next to the bin.",
                   "Please pick up the {o} and pass it to me. I am next to the bin.",
                   "Could you pick up the {o} and pass it to me? I'm next to the bin.",
                   "I am next to the bin. Pick up the {o} and pass it to me.",
                   "Pick up the {o} and hand it to me. I am next to the bin.",
                   "I'm next to the bin - can you pick up the {o} and pass it to me?",
                   "Pass me the {o}, please. I am next to the bin.",
                   "Grab the {o} and pass it over to me; I'm next to the bin."),
    "left_arm": ("Pick up the {o} with the left arm.", "Please pick up the {o} with the left arm.",
                 "Could you pick up the {o} with the left arm?",
                 "Use the left arm to pick up the {o}.", "With the left arm, pick up the {o}.",
                 "Pick the {o} up with the left arm.",
                 "I'd like you to pick up the {o} with the left arm.",
                 "Grab the {o} with the left arm, please."),
    "closer_bin": _fill(_PUT, what="the {o}", where="in the bin closer to it"),
    "closer_arm": ("Pick up the {o} with the arm closer to it.",
                   "Please pick up the {o} with the arm closer to it.",
                   "Could you pick up the {o} with the arm closer to it?",
                   "Pick the {o} up with the arm closer to it.",
                   "I'd like you to pick up the {o} with the arm closer to it.",
                   "Grab the {o} with the arm closer to it, please.",
                   "Can you pick up the {o} with the arm closer to it?",
                   "Pick up the {o}, using the arm closer to it."),
    "pick_up": ("Pick up the {o}.", "Please pick up the {o}.", "Could you pick up the {o}?",
                "Pick the {o} up, please.", "I'd like you to pick up the {o}.",
                "Can you pick up the {o}?", "Grab the {o}.", "Would you pick up the {o}?"),
    "handle": ("Pick up the {o} at the handle.", "Please pick up the {o} at the handle.",
               "Could you pick up the {o} at the handle?", "Pick the {o} up at the handle.",
               "I'd like you to pick up the {o} at the handle.",
               "Grab the {o} at the handle, please.", "Can you pick up the {o} at the handle?",
               "Pick up the {o} - at the handle, please."),
    "front": ("Move the {o} to the front of the table.",
              "Please move the {o} to the front of the table.",
              "Could you move the {o} to the front of the table?",
              "Move the {o} over to the front of the table, please.",
              "I'd like the {o} moved to the front of the table.",
              "The {o} should go to the front of the table.",
              "Can you bring the {o} to the front of the table?",
              "Take the {o} to the front of the table."),
    "mat_front": ("Move the {o} on the sticky rubber mat to the front of the table.",
                  "Please move the {o} on the sticky rubber mat to the front of the table.",
                  "Could you move the {o} on the sticky rubber mat to the front of the table?",
                  "The {o} on the sticky rubber mat should go to the front of the table.",
                  "I'd like the {o} on the sticky rubber mat moved to the front of the table.",
                  "Move the {o} that's on the sticky rubber mat to the front of the table.",
                  "Take the {o} on the sticky rubber mat to the front of the table, please.",
                  "Move the {o} to the front of the table - the one on the sticky rubber mat."),
}

_SORT = "sort things I like and dislike in blue and green plates"
_SORTING = {"preferences": (
    f"I like: {{likes}}. I don't like: {{dislikes}}. Can you {_SORT}?",
    f"I like: {{likes}}. I don't like: {{dislikes}}. Please {_SORT}.",
    f"Things I like: {{likes}}. Things I don't like: {{dislikes}}. Could you {_SORT}?",
    f"I like {{likes}}. I don't like {{dislikes}}. S{_SORT[1:]}, please.",
    f"I like: {{likes}}. I don't like: {{dislikes}}. I'd like you to {_SORT}.",
    f"Here's what I like: {{likes}}. And what I don't like: {{dislikes}}. Can you {_SORT}?",
    f"I like: {{likes}}. I don't like: {{dislikes}}. Would you {_SORT}?",
    f"I like: {{likes}}. I don't like: {{dislikes}}. In blue and green plates, can you "
    "sort things I like and dislike?")}

PHRASINGS: dict[str, tuple[str, ...]] = {
    f"{setting}/{name}": texts
    for setting, table in (("tabletop", _TABLETOP), ("kitchen", _KITCHEN),
                           ("bimanual", _BIMANUAL), ("sorting", _SORTING))
    for name, texts in table.items()}

HELDOUT_TEMPLATES = frozenset({"kitchen/caffeine_boost", "kitchen/winograd_flat"})
HELDOUT = frozenset(f"{key}/{i}" for key, texts in PHRASINGS.items()
                    if key not in HELDOUT_TEMPLATES for i in range(3, len(texts), 4))


def phrase(rng: np.random.Generator, key: str, **fields) -> tuple[str, str]:
    """A uniformly drawn phrasing of template ``key`` filled with ``fields`` (first letter
    upper-cased), and its id."""
    texts = PHRASINGS[key]
    index = int(rng.integers(len(texts)))
    text = texts[index].format(**fields)
    return text[0].upper() + text[1:], f"{key}/{index}"


def heldout(phrasing_id: str) -> bool:
    """True when the phrasing, or its whole template, is never used for training."""
    return phrasing_id in HELDOUT or phrasing_id.rsplit("/", 1)[0] in HELDOUT_TEMPLATES
