"""Instruction phrasings: same meaning and names as the original, held-out split, sampling."""
from __future__ import annotations

import re
from collections import defaultdict
from string import Formatter

import pytest

from knowno_drake.scenarios import SETTINGS, phrasings, sample, tabletop
from planners.actions import entry_objects
from knowno_drake.scenarios.phrasings import HELDOUT, HELDOUT_TEMPLATES, PHRASINGS, heldout

N = 400
# Words of the original templates that every phrasing keeps (fields are checked apart).
KEPT = ("drawer", "bin", "microwave", "stove", "bowl", "the fruit", "near", "counter",
        "a cola", "a soda", "a bag of chips", "a fruit", "a sponge", "a bottled drink",
        "something with a kick", "something fizzy", "healthy fruit", "wipe the table",
        "thirsty", "sweet or caffeinated", "snack", "until dinner", "citrus fruit",
        "chips", "too spicy", "whole grains", "crunchy", "salty", "caffeine boost",
        "bottled drink", "should have expired", "the left arm",
        "the bin closer to it", "the arm closer to it", "next to the bin", "at the handle",
        "on the sticky rubber mat", "to the front of the table", "I like", "I don't like",
        "blue and green plates")
# Names a sampled instruction must keep from the original wording of the same scenario.
NAMES = {name: (*m.OBJECTS, *m.PLACES) for name, m in SETTINGS.items()} | {
    "tabletop": (*tabletop.COLORS, *tabletop.KINDS, *(a for v in tabletop.KIND_ALIASES.values()
                                                      for a in v),
                 *tabletop.GENERIC_ALIASES, *(a for v in tabletop.COLOR_ALIASES.values()
                                              for a in v),
                 *tabletop.NUMERIC_WORDS, *tabletop.SPATIAL_CASES, *tabletop.RELATION_WORDS,
                 "a single", "a pair of", "two", "three", "all")}


def _fields(text: str) -> set[str]:
    return {f for _, f, _, _ in Formatter().parse(text) if f is not None}


def _count(name: str, text: str) -> int:
    return len(re.findall(rf"(?<![\w&'-]){re.escape(name.lower())}(?![\w&'-])", text.lower()))


def _setting(key: str) -> str:
    return key.split("/", 1)[0]


class _First:
    """A stand-in generator that always draws index 0: the original wording."""

    def integers(self, n):
        return 0


@pytest.fixture(scope="module")
def drawn():
    return {name: sample(name, N, seed=11) for name in SETTINGS}


@pytest.mark.parametrize("key", list(PHRASINGS))
def test_phrasings_keep_the_fields_and_words_of_the_original(key):
    texts = PHRASINGS[key]
    original = texts[0]
    assert 6 <= len(texts) and len(set(texts)) == len(texts)
    fields = {f: f"<{f}>" for f in _fields(original)}
    for text in texts:
        assert set(fields) - {"verb"} <= _fields(text) <= set(fields), text  # verbs mean alike
        out = text.format(**fields)
        for word in KEPT:
            assert _count(word, out) >= _count(word, original.format(**fields)), (word, text)


@pytest.mark.parametrize("name", list(SETTINGS))
def test_sampled_instructions_keep_the_names_of_the_original_wording(drawn, name, monkeypatch):
    module = SETTINGS[name]
    monkeypatch.setattr(module, "phrase",
                        lambda rng, key, **f: phrasings.phrase(_First(), key, **f))
    originals = sample(name, N, seed=11)
    for s, o in zip(drawn[name], originals):
        assert (s.objects, s.acceptable, s.category) == (o.objects, o.acceptable, o.category)
        assert o.meta["phrasing"].endswith("/0")
        for word in NAMES[name]:
            assert _count(word, s.instruction) >= _count(word, o.instruction), \
                (word, s.instruction, o.instruction)
        named = {obj for e in module.acceptable_at(o, ()) for obj in entry_objects(e)
                 if _count(obj, o.instruction)}
        assert all(_count(obj, s.instruction) for obj in named), (named, s.instruction)


def test_heldout_split():
    assert HELDOUT_TEMPLATES <= set(PHRASINGS) and HELDOUT <= {
        f"{k}/{i}" for k, texts in PHRASINGS.items() for i in range(len(texts))}
    for key, texts in PHRASINGS.items():
        ids = [f"{key}/{i}" for i in range(len(texts))]
        if key in HELDOUT_TEMPLATES:
            assert all(heldout(i) for i in ids)
            continue
        assert not heldout(ids[0]) and ids[0] not in HELDOUT
        assert all(heldout(i) == (i in HELDOUT) for i in ids)
        assert 0.15 <= sum(map(heldout, ids)) / len(ids) <= 0.35, key
    for name in SETTINGS:
        assert any(_setting(i) == name for i in HELDOUT)


def test_every_category_keeps_a_trainable_template(drawn):
    templates = defaultdict(set)
    for s in (s for scenarios in drawn.values() for s in scenarios):
        templates[s.setting, s.category].add(s.meta["phrasing"].rsplit("/", 1)[0])
    assert {k for ks in templates.values() for k in ks} == set(PHRASINGS)
    for (name, category), keys in templates.items():
        assert keys - HELDOUT_TEMPLATES, (name, category)


@pytest.mark.parametrize("name", list(SETTINGS))
def test_samples_carry_their_phrasing_and_mix_heldout_and_trainable(drawn, name):
    ids = [s.meta["phrasing"] for s in drawn[name]]
    for i in ids:
        key, index = i.rsplit("/", 1)
        assert _setting(key) == name and 0 <= int(index) < len(PHRASINGS[key])
    assert any(map(heldout, ids)) and not all(map(heldout, ids))
    if name == "tabletop":
        assert all(s.meta["case"] for s in drawn[name])


@pytest.mark.parametrize("name", list(SETTINGS))
def test_same_seed_same_scenarios(drawn, name):
    again = sample(name, N, seed=11)
    assert [s.to_dict() for s in again] == [s.to_dict() for s in drawn[name]]
    assert len({s.instruction for s in again}) > 1
