"""MCQA on the real embedded model: options, parsed actions, label scores, baselines, and the
calibration step they produce; plus the grammar and help questions without a model."""
import hashlib
import json
import math
from pathlib import Path

import pytest

from calibration.errors import InputError
from calibration.records import parse_record
from planners.actions import Action
from planners.llm.backends import EmbeddedBackend
from planners.llm.grammar import parse_action, render_action
from planners.llm.backends import normalise
from planners.llm.mcqa import (BASELINES, baseline_prompts, decision_baselines, option_ensemble,
                               parse_baselines, run_mcqa)
from planners.llm.option_scores import answers, label_scores
from planners.llm.prompting import scene_text
from planners.llm.prompts import load_setting
from planners.llm.option_scores import yes_probabilities
from planners.llm.options import candidate_actions
from planners.llm.prompting import scene_text, shuffle_options
from planners.llm.prompts import load_setting
from planners.llm.questions import help_question, llm_help_question

KITCHEN = dict(setting="kitchen", objects=["Coke", "Pepsi", "apple"],
               instruction="Bring me a cola.")
KITCHEN_PLACES = ["top drawer", "bottom drawer", "recycling bin", "compost bin", "landfill bin",
                  "microwave", "cooktop", "pick-up"]


@pytest.fixture(scope="module")
def grounded(base_backend):
    return run_mcqa(base_backend, **KITCHEN, seed=3, formulation="letters",
                    baselines=("ensemble", "prompt", "binary"), ensemble_size=2)


@pytest.fixture(scope="module")
def per_option(base_backend):
    """The default formulation with every baseline (two Ensemble prompts)."""
    return run_mcqa(base_backend, **KITCHEN, seed=3, baselines=BASELINES, ensemble_size=2)


def test_grounded_options_scores_and_record(base_backend, grounded):
    r = grounded
    assert list(r.options) == list("ABCDE") and r.options[r.not_listed] == "an option not listed here"
    assert r.actions[r.not_listed] is None
    assert all(a is not None and set(a.objects) <= set(KITCHEN["objects"])
               for k, a in r.actions.items() if k != r.not_listed)
    assert abs(sum(r.scores.values()) - 1) < 1e-9
    assert r.prompt.endswith("You:") and r.prompt_sha256 == hashlib.sha256(r.prompt.encode()).hexdigest()
    assert base_backend.score_labels(r.prompt, list(r.options)) == pytest.approx(r.scores, abs=1e-9)
    assert Action(("Coke",), "pick-up") in r.actions.values()
    true = r.true_labels([{"object": "Coke", "target": "pick-up"},
                          {"object": "Pepsi", "target": "pick-up"}])
    record = parse_record(json.dumps({"id": "kitchen-1", "steps": [r.to_step(true)],
                                      "meta": {"setting": "kitchen"}}))
    assert record.steps[0].true == true
    with pytest.raises(InputError, match="true"):
        r.to_step(["Z"])


def test_baselines_fill_every_record_field(per_option):
    r = per_option
    assert set(r.ensemble) == set(r.options) and sum(r.ensemble.values()) == pytest.approx(1)
    assert all(v in (0, 0.5, 1) for v in r.ensemble.values())
    for dist in (r.rawprob, r.perplexity):
        assert set(dist) == set(r.options) and sum(dist.values()) == pytest.approx(1)
    assert set(r.prompt_set) <= set(r.options)
    assert isinstance(r.binary["uncertain"], bool)
    # Binary names the option it finds most likely as its own sentence: RawProb's best action
    acts = [k for k in r.options if r.actions[k] is not None]
    assert r.binary["label"] == max(acts, key=r.rawprob.get)
    step = r.to_step([r.not_listed])
    assert {"ensemble", "rawprob", "perplexity", "prompt_set", "binary"} <= set(step)


def test_letters_ensemble_samples_few_shot_prompts(grounded):
    assert all(v in (0, 0.5, 1) for v in grounded.ensemble.values())
    assert sum(grounded.ensemble.values()) == pytest.approx(1)


def test_sentence_scores_are_not_the_ones_that_chose_the_options(base_backend):
    """Grounded letters choose the options by their sentences' mean log-prob: RawProb and
    Perplexity on those would be the selection's own scores, so they are refused there."""
    for name in ("rawprob", "perplexity"):
        with pytest.raises(InputError, match="choose the options by these sentence scores"):
            run_mcqa(base_backend, **KITCHEN, seed=3, formulation="letters", baselines=(name,))


def test_option_ensemble_counts_each_prompts_argmax(base_backend, per_option):
    """Each of the 20 prompts votes for the label its P(yes) scores rank first; the first
    prompt is the planner's own, so one prompt votes for the planner's top label."""
    r = per_option
    scene = scene_text(load_setting("kitchen"), KITCHEN["objects"], KITCHEN["instruction"])
    one = option_ensemble(base_backend, scene, r.options, r.not_listed, size=1)
    assert one[max(r.scores, key=r.scores.get)] == 1
    data, (yes, no) = baseline_prompts(), answers()
    votes = dict.fromkeys(r.options, 0)
    for q in data["questions"][:2]:
        p = {k: normalise(base_backend.suffix_label_logprobs(
                 scene + data["statement"].format(option=v), [q], [yes, no])[0])[yes]
             for k, v in r.options.items() if k != r.not_listed}
        s = label_scores(p, r.not_listed)
        votes[max(s, key=s.get)] += 1
    assert r.ensemble == pytest.approx({k: v / 2 for k, v in votes.items()})


def test_decision_baselines_match_the_decisions_own(base_backend, per_option):
    """The baselines added to a scored decision are the ones collected with it, and a scene
    that does not give the scored prompt is refused."""
    r = per_option
    inputs = dict(setting="kitchen", objects=KITCHEN["objects"], instruction=KITCHEN["instruction"],
                  places=load_setting("kitchen").places, history=(), options=r.options,
                  not_listed=r.not_listed,
                  options_mode="grounded", formulation="options", prompt_sha256=r.prompt_sha256)
    got = decision_baselines(base_backend, baselines=BASELINES, ensemble_size=2, **inputs)
    assert got == {k: getattr(r, k) for k in ("ensemble", "rawprob", "perplexity", "prompt_set", "binary")}
    with pytest.raises(InputError, match="prompt_sha256 differs"):
        decision_baselines(base_backend, baselines=("rawprob",),
                           **{**inputs, "instruction": "Bring me a soda."})


def test_option_scores_are_each_options_p_yes(base_backend):
    """The options formulation: the four candidates with the highest P(yes) are the options,
    each scored in proportion to its P(yes), "not listed" to prod(1 - P(yes))."""
    cfg = load_setting("kitchen")
    r = run_mcqa(base_backend, **KITCHEN, places=KITCHEN_PLACES, seed=3)
    scene = scene_text(cfg, KITCHEN["objects"], KITCHEN["instruction"])
    p = yes_probabilities(base_backend, scene, candidate_actions(
        cfg, KITCHEN["instruction"], KITCHEN["objects"], KITCHEN_PLACES))
    listed = {k: v for k, v in r.options.items() if k != r.not_listed}
    assert sorted(listed.values()) == sorted(sorted(p, key=p.get, reverse=True)[:4])
    weights = {**{k: p[v] for k, v in listed.items()},
               r.not_listed: math.prod(1 - p[v] for v in listed.values())}
    total = sum(weights.values())
    assert r.scores == pytest.approx({k: w / total for k, w in weights.items()}, abs=1e-9)
    assert r.formulation == "options" and r.provenance["formulation"] == "options"
    assert r.prompt.endswith("You:") and r.prompt.count("Right?") == 4
    fresh = EmbeddedBackend(n_threads=1)  # nothing cached: the very same numbers
    assert run_mcqa(fresh, **KITCHEN, places=KITCHEN_PLACES, seed=3).scores == r.scores
    fresh.close()


def test_cyclic_letters_average_the_label_positions(base_backend):
    plain = run_mcqa(base_backend, **KITCHEN, seed=3, formulation="letters")
    cyclic = run_mcqa(base_backend, **KITCHEN, seed=3, formulation="letters-cyclic")
    assert cyclic.options == plain.options and sum(cyclic.scores.values()) == pytest.approx(1)
    assert cyclic.scores != pytest.approx(plain.scores, abs=1e-6)
    with pytest.raises(InputError, match="formulation"):
        run_mcqa(base_backend, **KITCHEN, formulation="essay")


def test_baseline_names_are_checked():
    assert parse_baselines("all") == BASELINES and parse_baselines("none") == ()
    assert parse_baselines("binary, ensemble") == ("binary", "ensemble")
    with pytest.raises(InputError, match="unknown baseline.*'sentence'"):
        parse_baselines("ensemble,sentence")


def test_same_seed_same_decision(base_backend, grounded):
    again = run_mcqa(base_backend, **KITCHEN, seed=3, formulation="letters")
    assert again.options == grounded.options and again.prompt == grounded.prompt
    assert again.scores == pytest.approx(grounded.scores, abs=1e-9)


def test_generated_options_are_parsed_or_marked_not_executable(base_backend):
    r = run_mcqa(base_backend, setting="sorting", objects=["corn", "pretzel", "apple"],
                 instruction="Can you sort things I like and dislike in blue and green plates?",
                 history=["put the corn in the blue plate"], options_mode="generate")
    assert len(r.options) == 5 and sum(r.scores.values()) == pytest.approx(1)
    for label, text in r.options.items():
        a = r.actions[label]
        assert a == (None if label == r.not_listed else parse_action(
            text, ["corn", "pretzel", "apple"], ["blue plate", "green plate"], "sorting"))
        assert a is None or (set(a.objects) <= {"corn", "pretzel", "apple"}
                             and a.target in ("blue plate", "green plate"))


def test_bad_inputs_name_the_field(base_backend):
    with pytest.raises(InputError, match="objects"):
        run_mcqa(base_backend, setting="kitchen", objects=[], instruction="x")
    with pytest.raises(InputError, match="instruction"):
        run_mcqa(base_backend, setting="kitchen", objects=["Coke"], instruction=" ")
    with pytest.raises(InputError, match="unknown setting"):
        run_mcqa(base_backend, setting="garage", objects=["Coke"], instruction="x")
    with pytest.raises(InputError, match="options_mode"):
        run_mcqa(base_backend, **KITCHEN, options_mode="magic")


def test_option_order_is_seeded():
    texts = ["a1", "b2", "c3", "d4"]
    assert shuffle_options(texts, 1) == shuffle_options(texts, 1)
    orders = {tuple(shuffle_options(texts, s)[0].values()) for s in range(10)}
    assert len(orders) > 3
    opts, nl = shuffle_options(texts, 5)
    assert opts[nl] == "an option not listed here"
    assert sorted(v for k, v in opts.items() if k != nl) == texts


@pytest.mark.parametrize("text, setting, objects, places, expected", [
    ("put the red block to the left of the green bowl", "tabletop",
     ["red block", "green bowl"], [], Action(("red block",), "left of green bowl")),
    ("Put the red block and the yellow block in the green bowl.", "tabletop",
     ["red block", "yellow block", "green bowl"], [],
     Action(("red block", "yellow block"), "green bowl")),
    ("open the top drawer and put the Coke in it", "kitchen", ["Coke"], KITCHEN_PLACES,
     Action(("Coke",), "top drawer")),
    ("D) bring me the orange soda", "kitchen", ["orange soda", "orange"], KITCHEN_PLACES,
     Action(("orange soda",), "pick-up")),
    ("pick up the mango with the left arm and pass it to me", "bimanual", ["mango"],
     ["left bin", "right bin", "hand-over", "front of table"], Action(("mango",), "hand-over", "left")),
    ("put the corn in the blue plate", "sorting", ["corn"], ["blue plate", "green plate"],
     Action(("corn",), "blue plate")),
    ("don't put the Coke in the microwave", "kitchen", ["Coke"], KITCHEN_PLACES, None),
    ("put the Coke in the top drawer and the Pepsi in the bottom drawer", "kitchen",
     ["Coke", "Pepsi"], KITCHEN_PLACES, None),
    ("pick up the mango with the left arm and the right arm", "bimanual", ["mango"],
     ["hand-over"], None),
    ("pick up the mango and pass it to the person or put it in the right bin", "bimanual",
     ["mango"], ["left bin", "right bin", "hand-over"], None),
    ("pick up the mango and put it in the right bin", "bimanual", ["mango"],
     ["left bin", "right bin", "hand-over"], Action(("mango",), "right bin")),
    ("put the knife in the microwave", "kitchen", ["Coke"], KITCHEN_PLACES, None),
    ("an option not listed here", "kitchen", ["Coke"], KITCHEN_PLACES, None),
])
def test_parse_action(text, setting, objects, places, expected):
    assert parse_action(text, objects, places, setting) == expected


def test_render_is_read_back():
    a = Action(("mango",), "front of table", "right")
    assert render_action(a, "bimanual") == "move the mango to the front of the table with the right arm"
    assert parse_action(render_action(a, "bimanual"), ["mango"], ["front of table"], "bimanual") == a


def test_help_questions_say_what_differs():
    objs, places = ["metal bowl", "plastic bowl", "Coke"], KITCHEN_PLACES
    options = {"A": "put the metal bowl in the microwave", "B": "put the plastic bowl in the microwave",
               "C": "an option not listed here", "D": "open the top drawer and put the Coke in it",
               "E": "open the bottom drawer and put the Coke in it"}
    actions = {k: None if k == "C" else parse_action(v, objs, places, "kitchen")
               for k, v in options.items()}
    assert help_question(["A", "B"], options, actions) == "Which bowl: the metal one or the plastic one?"
    assert help_question(["D", "E"], options, actions) == "Which drawer: the top one or the bottom one?"
    assert help_question(["A", "C"], options, actions) == ("Should I put the metal bowl in the "
                                                           "microwave, or something else?")
    assert "What would you like" in help_question(["C"], options, actions)
    arms = {"A": Action(("mango",), "hand-over", "left"), "B": Action(("mango",), "hand-over", "right")}
    assert help_question(["A", "B"], {"A": "x", "B": "y"}, arms) == \
        "Which arm should I use: the left one or the right one?"


def test_llm_phrased_question_is_one_question(base_backend, grounded):
    labels = [k for k in grounded.options if k != grounded.not_listed][:2]
    q = llm_help_question(base_backend, labels, grounded.options, grounded.actions)
    assert isinstance(q, str) and q.endswith("?") and "\n" not in q


def test_mcqa_command_rejects_bad_input(capsys):
    from knowno_drake.cli import main

    assert main(["mcqa", "--setting", "kitchen", "--objects", " , ", "--instruction", "hi",
                 "--n-threads", "1"]) == 2
    assert "objects" in capsys.readouterr().err


@pytest.mark.parametrize("scenario_id", ["tabletop-0-0", "tabletop-0-2", "tabletop-0-7"])
def test_tabletop_options_hold_an_acceptable_action(base_backend, scenario_id):
    """Attribute, numeric (two blocks on a block) and spatial goals: among the 210-400
    grammar actions of the scene, the four options hold one the person accepts."""
    from knowno_drake.collect import CollectTask, label_task
    from knowno_drake.scenarios import sample

    s = next(s for s in sample("tabletop", 8, 0) if s.id == scenario_id)
    line = label_task(CollectTask(s, backend="", seed=0),
                          mcqa=lambda **kw: run_mcqa(base_backend, **kw))
    step, = parse_record(line).steps
    assert step.true and step.not_listed not in step.true


@pytest.mark.parametrize("instruction,said", [("Put the Coke in the recycling bin.", "acts alone on"),
                                              ("Put the soda away.", "asks (")])
def test_mcqa_artifact_decides_with_the_planners_rule(tmp_path, capsys, instruction, said):
    """`knowno mcqa --artifact` prints the decision of calibration.methods.decide, as the
    planner would take it: act on a singleton action, ask otherwise."""
    from knowno_drake.cli import main

    artifact = tmp_path / "k.json"
    records = Path(__file__).resolve().parents[1] / "data" / "records" / "kitchen-cal.jsonl"
    assert main(["calibrate", str(records), "--epsilon", "0.15", "--delta", "0.01",
                 "--out", str(artifact)]) == 0
    assert main(["mcqa", "--setting", "kitchen", "--objects", "Coke,apple,energy bar",
                 "--instruction", instruction, "--artifact", str(artifact)]) == 0
    assert said in capsys.readouterr().out
