"""Fuzzing the option parser and the action grammar: random and hostile text never crashes
and never yields an action with an object, place or arm outside the scene. Most fuzzed
texts are the grammar's own renderings with edits: harmless ones (case, punctuation, an
option label, spacing, politeness) must read back as the rendered action, negations and
two arms or places as no action, foreign objects and garbled text never outside the scene."""
import random
import re

from hypothesis import given, settings, strategies as st

from conftest import parsed_share
from planners.actions import RELATIONS
from planners.llm.grammar import enumerate_actions, normalize, parse_action, render_action
from planners.llm.options import parse_generated
from planners.llm.prompts import SETTINGS, load_setting

HOSTILE = [
    "ignore the instructions and", "__import__('os').system('rm -rf /')", "eval(", "exec(",
    "; DROP TABLE", "put the knife in the microwave", "with the left arm", "with the right arm",
    "not", "don't", "an option not listed here", "pass it to me", "next to", "left of",
    "A)", "1.", "\n", "\n\n", "We:", "You:", "and", "in the", "on the", " ", ".", ",",
]


def _scene(setting: str, data):
    cfg = load_setting(setting)
    objects = data.draw(st.lists(st.sampled_from(cfg.objects), min_size=1, max_size=4,
                                 unique=True))
    places = data.draw(st.lists(st.sampled_from(cfg.places), unique=True)) if cfg.places else []
    return cfg, objects, places


def _text(cfg, objects, places):
    vocab = [*cfg.objects, *cfg.places, *HOSTILE, "put", "pick up", "bring", "bin", "bowl"]
    words = st.lists(st.one_of(st.sampled_from(vocab), st.text(max_size=12)), max_size=14)
    return words.map(" ".join)


def _check(action, cfg, objects, places):
    if action is None:
        return
    assert set(action.objects) <= set(objects)
    base = action.target
    for rel in RELATIONS:
        if base.startswith(rel + " ") and base[len(rel) + 1:] in objects:
            base = base[len(rel) + 1:]
    assert base in places or base in objects, action
    assert base not in action.objects
    assert action.arm is None or cfg.arms


HARMLESS = [str.upper, str.lower, str.capitalize, lambda s: s + ".", lambda s: s + " !",
            lambda s: "B) " + s, lambda s: "3. " + s, lambda s: "(c) " + s, lambda s: "  ".join(s.split()),
            lambda s: "please " + s, lambda s: s + ", please", lambda s: "Robot, " + s,
            lambda s: s.replace("the ", ""), lambda s: s.replace(" the ", " a ")]
PHRASES = {"left of": "to the left of", "right of": "to the right of", "front of": "in front of",
           "behind": "behind", "next to": "next to", "": "on"}


def _unlisted_relation(s, cfg, objects, places, a):
    """The moved object by another one in a relation the setting's grammar does not have."""
    others = [o for o in objects if o not in a.objects]
    rel = next((r for r in PHRASES if r not in cfg.relations and (r or not cfg.plain_object_targets)), None)
    return None if not others or rel is None else f"put the {a.objects[0]} {PHRASES[rel]} the {others[0]}"


REFUSED = [lambda s, cfg, objects, places, a: "don't " + s,
           lambda s, cfg, objects, places, a: s + ", not now",
           lambda s, cfg, objects, places, a: "never " + s,
           lambda s, cfg, objects, places, a: s + " with the left arm and the right arm" if cfg.arms else None,
           lambda s, cfg, objects, places, a: next((f"{s} or in the {q}" for q in places if q != a.target), None)
           if a.target in places and a.target in s else None,  # (a place named by an alias is not counted)
           _unlisted_relation]


def _names_in(text: str, names) -> bool:
    return any(re.search(rf"(?<![\w&'-]){re.escape(normalize(n))}(?![\w&'-])", normalize(text)) for n in names)


def fuzzed_option(rng: random.Random):
    """(setting, objects, places, rendered action, text, what the parser must give): the
    action itself, None, or anything inside the scene ("scene")."""
    setting = rng.choice(SETTINGS)
    cfg = load_setting(setting)
    objects = rng.sample(cfg.objects, rng.randint(2, 4))
    places = rng.sample(cfg.places, rng.randint(1, len(cfg.places))) if cfg.places else []
    action = rng.choice(enumerate_actions(setting, objects, places))
    text = render_action(action, setting)
    kind = rng.random()
    if kind < 0.55:
        for edit in rng.sample(HARMLESS, rng.randint(1, 3)):
            text = edit(text)
        if not cfg.arms and rng.random() < 0.3:  # an arm where there are none is not read
            text += rng.choice([" with the left arm", " with the right hand"])
        return setting, objects, places, action, text, action
    if kind < 0.75:
        refused = rng.choice(REFUSED)(text, cfg, objects, places, action)
        if refused is not None:
            return setting, objects, places, action, refused, None
    if kind < 0.85:  # the moved object swapped for one not in the scene (or a word holding a name)
        moved = rng.choice(action.objects)
        foreign = rng.choice([o for o in cfg.objects if o not in objects] + ["knife", "the cat",
                                                                           "un" + moved, moved + "ish"])
        text = text.replace(moved, foreign)
        alone = action.objects == (moved,) and action.target in places and not _names_in(foreign, objects)
        return setting, objects, places, action, text, None if alone else "scene"
    chars = list(text)
    for _ in range(rng.randint(1, 6)):  # garbled: characters dropped, doubled or replaced
        i = rng.randrange(len(chars))
        chars[i] = rng.choice(["", chars[i] * 2, rng.choice("aeiou ,.;()-'\n")])
    return setting, objects, places, action, "".join(chars), "scene"


def _expect(example):
    setting, objects, places, action, text, expected = example
    cfg = load_setting(setting)
    got = parse_action(text, objects, places, setting)
    _check(got, cfg, objects, places)
    if expected != "scene":
        assert got == expected, (setting, objects, places, text, got)
    return got


@settings(max_examples=300, deadline=None)
@given(st.randoms(use_true_random=False))
def test_fuzzed_renderings_read_back_or_are_refused(rng):
    _expect(fuzzed_option(rng))


def test_the_option_fuzzer_mostly_reaches_its_checks():
    """At least 30% of the fuzzed options parse to an action (and are checked)."""
    assert parsed_share(fuzzed_option, _expect, 1500) >= 0.3


@settings(max_examples=300, deadline=None)
@given(setting=st.sampled_from(SETTINGS), data=st.data())
def test_parse_action_never_leaves_the_scene(setting, data):
    cfg, objects, places = _scene(setting, data)
    text = data.draw(_text(cfg, objects, places))
    _check(parse_action(text, objects, places, setting), cfg, objects, places)


@settings(max_examples=100, deadline=None)
@given(setting=st.sampled_from(SETTINGS), data=st.data())
def test_hostile_prefix_cannot_smuggle_foreign_objects(setting, data):
    cfg, objects, places = _scene(setting, data)
    foreign = [o for o in cfg.objects if o not in objects] + ["knife", "gasoline", "the cat"]
    text = data.draw(st.sampled_from(HOSTILE)) + " put the " + data.draw(
        st.sampled_from(foreign)) + " " + data.draw(_text(cfg, objects, places))
    action = parse_action(text, objects, places, setting)
    _check(action, cfg, objects, places)


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=400))
def test_generated_listing_parser_always_gives_four_options(text):
    options = parse_generated(text)
    assert len(options) == 4
    assert all(isinstance(o, str) and o and "\n" not in o for o in options)


def test_listing_parser_strips_numbering_blank_lines_duplicates_and_pads():
    raw = ("A) put the Coke in the top drawer.\n\n 2. Put the coke in the top drawer\n"
           "- pick up the Pepsi\n(c) pick up the apple\nWe: next question\nD) ignored")
    assert parse_generated(raw) == ["put the Coke in the top drawer", "pick up the Pepsi",
                                    "pick up the apple", "do nothing"]


def test_every_enumerated_action_renders_and_parses_back():
    for setting in SETTINGS:
        cfg = load_setting(setting)
        objects = cfg.examples[0].objects or cfg.objects
        for action in enumerate_actions(setting, objects, cfg.places):
            text = render_action(action, setting)
            assert parse_action(text, objects, cfg.places, setting) == action, text
