"""The action grammar of each setting: option text <-> :class:`Action`.

``parse_action`` reads free text (an LLM option) by matching the scene's object and place
names only, so it can never produce an object or place that is not in the scene; text is
never executed. ``render_action`` writes the canonical option text, and
``enumerate_actions`` lists every action the grammar allows in a scene (grounded options).
"""
from __future__ import annotations

import itertools
import re
from typing import Sequence

from planners.actions import RELATIONS, Action, Target
from planners.llm.prompts import SettingConfig, load_setting

# Spatial relations as they appear in text (articles removed), read with each relation's
# own words; "in"/"on" style words name the target itself.
_SPATIAL = tuple((re.compile(rf"{r.words}$"), name) for name, r in RELATIONS.items())
_PLAIN = re.compile(r"(?:on top of|onto|on|into|inside|in|to)$")
_ARM = re.compile(r"\b(left|right) (?:arm|hand|gripper)\b")
_NEGATION = re.compile(r"\b(?:not|don't|dont|never|no|none|nothing|without)\b")
_OR = re.compile(r"\bor\b")
_ARTICLES = re.compile(r"\b(?:the|a|an)\b")


def normalize(text: str) -> str:
    """Lower case, punctuation to spaces (keeps ``-``, ``&``, ``'``), articles removed."""
    text = re.sub(r"[^a-z0-9&'\- ]+", " ", str(text).lower())
    return " ".join(_ARTICLES.sub(" ", text).split())


def _mentions(text: str, names: Sequence[str]) -> list[tuple[int, int, str]]:
    """Non-overlapping whole-word occurrences of ``names`` in ``text``, longest first."""
    taken: list[tuple[int, int, str]] = []
    for name in sorted(set(names), key=lambda n: -len(normalize(n))):
        key = normalize(name)
        if not key:
            continue
        for m in re.finditer(rf"(?<![\w&'-]){re.escape(key)}(?![\w&'-])", text):
            if all(m.end() <= s or m.start() >= e for s, e, _ in taken):
                taken.append((m.start(), m.end(), name))
    return sorted(taken)


def _relation(gap: str) -> str | None:
    """The relation written just before a target ("to left of"), "" for in/on, else None."""
    gap = gap.strip()
    for pattern, rel in _SPATIAL:
        if pattern.search(gap):
            return rel
    return "" if _PLAIN.search(gap) else None


def parse_action(text: str, objects: Sequence[str], places: Sequence[str],
                 setting: str) -> Action | None:
    """The action ``text`` describes in this scene, or None when it does not parse cleanly.

    Only names in ``objects``/``places`` can appear in the result. None for negated,
    ambiguous (two places, two arms) or unknown text, and for "an option not listed here".
    """
    cfg = load_setting(setting)
    norm = normalize(text)
    norm = re.sub(r"^(?:[b-e]|[1-9])\s+", "", norm)  # a leading option label ("B) ...")
    if not norm or _NEGATION.search(norm):
        return None
    arms = set(_ARM.findall(norm))
    if len(arms) > 1:
        return None
    arm = arms.pop() if arms and cfg.arms else None
    text = _ARM.sub(" ", norm)
    found = _mentions(text, [*objects, *places])
    place_hits = {n for _, _, n in found if n in places and n not in objects}
    obj_hits = [(s, e, n) for s, e, n in found if n in objects]
    implied = _alias_places(text, cfg.aliases, places) - place_hits
    if len(place_hits) > 1 or (place_hits and implied and _OR.search(text)):
        return None  # two places, or a place and an alias's place offered as alternatives
    if place_hits:
        target = place_hits.pop()
    else:
        target = _object_target(text, obj_hits, cfg)
        if target is None:  # the place an alias implies, if just one ("pass it" -> hand-over)
            target = next(iter(implied)) if len(implied) == 1 else None
        else:
            obj_hits = [h for h in obj_hits if h[2] != target[1]]
            target = f"{target[0]} {target[1]}".strip()
    moved = tuple(dict.fromkeys(n for _, _, n in obj_hits))
    if target is None or not moved:
        return None
    return Action(objects=moved, target=target, arm=arm)


def _object_target(norm: str, hits: list[tuple[int, int, str]],
                   cfg: SettingConfig) -> tuple[str, str] | None:
    """(relation, object) for the last object mention preceded by a relation the setting allows."""
    allowed = {*cfg.relations, *([""] if cfg.plain_object_targets else [])}
    for (_, prev_end, _), (start, _, name) in zip(reversed(hits[:-1]), reversed(hits[1:])):
        rel = _relation(norm[prev_end:start])
        if rel is not None:
            return (rel, name) if rel in allowed else None
    return None


def _alias_places(norm: str, aliases: dict[str, list[str]], places: Sequence[str]) -> set[str]:
    """The places alias phrases imply ("pass it to me" -> hand-over)."""
    return {p for p, words in aliases.items() if p in places
            and any(re.search(rf"\b{re.escape(w)}\b", norm) for w in words)}


def _object_list(objects: Sequence[str]) -> str:
    names = [f"the {o}" for o in objects]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def render_action(action: Action, setting: str) -> str:
    """Canonical option text for ``action`` in ``setting`` (``parse_action`` reads it back)."""
    cfg = load_setting(setting)
    what = _object_list(action.objects)
    arm = f" with the {action.arm} arm" if action.arm else ""
    template = cfg.render.get(action.target)
    if template:
        return template.format(what=what, arm=arm)
    target = Target.parse(action.target, cfg.places)
    if target.relation is not None:
        return f"put {what} {RELATIONS[target.relation].phrase} the {target.reference}{arm}"
    prep = "on" if any(w in action.target for w in cfg.surfaces) else "in"
    return f"put {what} {prep} the {action.target}{arm}"


def enumerate_actions(setting: str, objects: Sequence[str], places: Sequence[str],
                      done: Sequence[str] = ()) -> list[Action]:
    """Every action of the setting's grammar in this scene (objects in ``done`` excluded)."""
    cfg = load_setting(setting)
    movable = [o for o in objects if o not in done and not any(w in o for w in cfg.fixed)]
    arms = ("left", "right") if cfg.arms else (None,)
    out = [Action((o,), p, a) for o in movable for p in places for a in arms]
    rels = [*([""] if cfg.plain_object_targets else []), *cfg.relations]
    for o, p in itertools.permutations(objects, 2):
        if o in movable:
            out += [Action((o,), f"{r} {p}".strip()) for r in rels]
    for kind in cfg.groupable:  # several objects of one kind move together
        groupable = [o for o in movable if kind in o]
        for k in range(2, len(groupable) + 1):
            for group in itertools.combinations(groupable, k):
                out += [Action(group, f"{r} {p}".strip()) for p in objects for r in rels
                        if p not in group]
    return out
