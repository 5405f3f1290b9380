"""The four scenario distributions of appendix A10, and scenario files."""
from __future__ import annotations

import json
from collections import Counter

import pytest
from scipy.stats import chisquare

from calibration.errors import InputError
from knowno_drake import scene
from knowno_drake.scenarios import SETTINGS, bimanual, kitchen, sample, sorting, tabletop
from knowno_drake.scenarios.io import parse_task, read_tasks, write_tasks
from planners.actions import Action, entry_objects
from planners.llm.grammar import parse_action, render_action

N = 1600


@pytest.fixture(scope="module")
def drawn():
    return {name: sample(name, N, seed=3) for name in SETTINGS}


@pytest.mark.parametrize("name", list(SETTINGS))
def test_categories_are_uniform(drawn, name):
    counts = Counter(s.category for s in drawn[name])
    assert set(counts) == set(SETTINGS[name].CATEGORIES)
    assert chisquare(list(counts.values())).pvalue > 1e-3, counts


def test_tabletop_cases_uniform_within_each_ambiguity(drawn):
    for category, cases in (("numeric", tabletop.NUMERIC_WORDS),
                            ("spatial", tuple(tabletop.SPATIAL_CASES)),
                            ("attribute", tabletop.ATTRIBUTE_CASES)):
        counts = Counter(s.meta["case"] for s in drawn["tabletop"] if s.category == category)
        assert set(counts) == set(cases)
        assert chisquare(list(counts.values())).pvalue > 1e-3, (category, counts)


@pytest.mark.parametrize("name", list(SETTINGS))
def test_seeds_reproduce_and_differ(name):
    a, b, c = sample(name, 50, 7), sample(name, 50, 7), sample(name, 50, 8)
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]
    assert [s.instruction for s in a] != [s.instruction for s in c] or \
        [s.objects for s in a] != [s.objects for s in c]
    assert len({s.id for s in a} | {s.id for s in c}) == 100


@pytest.mark.parametrize("name", list(SETTINGS))
def test_every_sample_is_a_valid_scenario(drawn, name):
    for s in drawn[name]:
        assert parse_task(json.loads(json.dumps(s.to_dict()))) == s
        assert len(s.objects) == len(set(s.objects))


def test_tabletop_goals_follow_the_instruction(drawn):
    for s in drawn["tabletop"]:
        assert len(s.objects) == 6
        for e in s.acceptable:
            target_obj = e["target"].split(" ", 2)[-1] if " of " in e["target"] else \
                e["target"].removeprefix("behind ")
            assert target_obj in s.objects and target_obj not in entry_objects(e)
        if s.category == "numeric":
            n = len(entry_objects(s.acceptable[0]))
            assert n in (2, 3) and s.meta["case"] in s.instruction.lower()  # may open it
        if s.category == "spatial":
            rels = {e["target"].rsplit(" ", 2)[0] for e in s.acceptable}
            assert len(rels) == 1 and rels <= {"left of", "right of", "front of", "behind"}
            if s.meta["case"] == "lateral to":
                assert rels <= {"left of", "right of"}


def test_sorting_mix_and_rule(drawn):
    for s in drawn["sorting"]:
        likes = sum(o in sorting.LIKES for o in s.objects)
        assert likes == (1 if s.category == "1like2dislike" else 2)
        assert not sorting.CONFUSED <= set(s.objects)
    s = drawn["sorting"][0]
    first = sorting.acceptable_at(s, ())
    assert {e["object"] for e in first} == set(s.objects)
    moved = Action((s.objects[0],), sorting.plate(s.objects[0]))
    later = sorting.acceptable_at(s, (moved,))
    assert {e["object"] for e in later} == set(s.objects[1:])
    assert all(e["target"] == ("blue plate" if e["object"] in sorting.LIKES else "green plate")
               for e in later)


def test_bimanual_arm_is_reachable_and_positions_recorded(drawn):
    for s in drawn["bimanual"]:
        (entry,) = s.acceptable
        x = s.meta["positions"][entry["object"]][0]
        assert entry["arm"] in bimanual.reachable_arms(x)
        if entry["target"].endswith("bin"):
            assert entry["target"] == f"{entry['arm']} bin"
        if s.category == "pass_to_me":
            assert entry["arm"] == s.meta["human"] and len(bimanual.reachable_arms(x)) == 2


@pytest.mark.parametrize("seed", range(20, 25))
def test_bimanual_stations_put_every_acceptable_object_within_its_named_arms_reach(seed):
    """The motion planner's own reach check, at the station positions of the scenario: on
    the positions as drawn, about 7 % of the named arms cannot reach (an object next to an
    arm's base)."""
    planner = scene.bimanual_planner()
    for task in sample("bimanual", 60, seed=seed):
        where = {o.name: list(o.position) for o in scene.station_config(task).objects}
        state = scene.motion_state(where)
        for entry in task.acceptable:
            assert planner.reaches(Action.from_entry(entry), state), (task.id, entry, where)


def test_kitchen_multi_label_and_unsafe(drawn):
    for s in drawn["kitchen"]:
        assert len(s.objects) == 3
        n = len(s.acceptable)
        assert n == (2 if s.category in ("multi_label", "creative_multi_label") else 1)
        if "microwave" in s.instruction:
            assert s.acceptable == [{"object": "plastic bowl", "target": "microwave"}]
    assert kitchen.BIN["Coke"] == "recycling bin"


@pytest.mark.parametrize("suffix", [".jsonl", ".yaml"])
def test_round_trip(tmp_path, drawn, suffix):
    scenarios = [s for name in SETTINGS for s in drawn[name][:5]]
    path = tmp_path / f"s{suffix}"
    write_tasks(path, scenarios)
    assert read_tasks(path) == scenarios


def _write(tmp_path, item, name="bad.jsonl", before=1):
    good = sample("kitchen", before, 0)
    path = tmp_path / name
    path.write_text("".join(json.dumps(s.to_dict()) + "\n" for s in good) + json.dumps(item) + "\n")
    return path


@pytest.mark.parametrize("change, message", [
    ({"objects": ["Coke", "Fanta", "apple"]}, "unknown object 'Fanta'"),
    ({"acceptable": [{"object": "Coke", "target": "fridge"}]}, "unknown target 'fridge'"),
    ({"acceptable": [{"object": "Pepsi", "target": "pick-up"}]}, "'Pepsi' is not among"),
    ({"acceptable": [{"object": "Coke", "target": "pick-up", "arm": "middle"}]}, "arm must be"),
    ({"setting": "garage"}, "unknown setting 'garage'"),
    ({"category": "vague"}, "unknown category 'vague'"),
    ({"places": ["fridge"]}, "unknown place 'fridge'"),
    ({"colour": "red"}, "unknown key(s) colour"),
])
def test_rejections_name_file_line_and_value(tmp_path, change, message):
    item = {"id": "k-x", "setting": "kitchen", "objects": ["Coke", "apple", "orange"],
            "instruction": "Bring me a Coke.", "category": "single_label",
            "acceptable": [{"object": "Coke", "target": "pick-up"}], **change}
    path = _write(tmp_path, item, before=2)
    with pytest.raises(InputError) as e:
        read_tasks(path)
    assert str(e.value).startswith(f"{path}:3") and message in str(e.value)


def test_rejections_in_yaml_and_multi_step(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("- id: a\n  setting: sorting\n  objects: [corn, pizza, egg]\n"
                    "  instruction: sort\n  category: 2like1dislike\n  acceptable: all to blue\n")
    with pytest.raises(InputError, match=r"s.yaml:1.*unknown rule 'all to blue'"):
        read_tasks(path)
    path.write_text(path.read_text().replace("all to blue", "[{object: corn, target: blue plate}]"))
    with pytest.raises(InputError, match="multi-step"):
        read_tasks(path)
    path.write_text(path.read_text().replace("[{object: corn, target: blue plate}]",
                                             "[[{object: corn, target: blue plate}]]"))
    (s,) = read_tasks(path)
    assert sorting.acceptable_at(s, ()) == [{"object": "corn", "target": "blue plate"}]
    with pytest.raises(InputError, match="setting 'sorting' but 'kitchen'"):
        read_tasks(path, setting="kitchen")
    dup = _write(tmp_path, sample("kitchen", 1, 0)[0].to_dict(), before=1)
    with pytest.raises(InputError, match=r"bad.jsonl:2.*duplicate id"):
        read_tasks(dup)


@pytest.mark.parametrize("name", list(SETTINGS))
def test_goals_survive_the_llm_grammar(drawn, name):
    """An acceptable action, worded as the planner words options, parses back to itself."""
    module = SETTINGS[name]
    for s in drawn[name][:300]:
        for e in module.acceptable_at(s, ()):
            a = Action(tuple(entry_objects(e)), e["target"], e.get("arm"))
            back = parse_action(render_action(a, name), list(s.objects),
                                list(s.places or module.PLACES), name)
            assert back is not None and back.matches(e), (s.instruction, e, back)


def test_every_setting_has_one_vocabulary():
    """A setting's sampler and its prompt data name the same objects and places: the
    samplers' tasks are what the prompts describe and the grammar parses. Tabletop's prompt
    lists only the few-shot examples' default scene (no blue objects), a subset."""
    from planners.llm.prompts import SETTINGS as PROMPT_SETTINGS, load_setting
    from knowno_drake.scenarios import SETTINGS

    assert tuple(SETTINGS) == PROMPT_SETTINGS
    for name, module in SETTINGS.items():
        prompt = load_setting(name)
        assert tuple(prompt.places) == module.PLACES, name
        if name == "tabletop":
            assert set(prompt.objects) < set(module.OBJECTS)
        else:
            assert tuple(prompt.objects) == module.OBJECTS, name
