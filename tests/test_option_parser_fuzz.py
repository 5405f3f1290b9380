"""Fuzzing the option parser and the action grammar: random and hostile text never crashes
and never yields an action with an object, place or arm outside the scene."""
from hypothesis import given, settings, strategies as st

from planners.actions import RELATIONS
from planners.llm.grammar import enumerate_actions, parse_action, render_action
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
