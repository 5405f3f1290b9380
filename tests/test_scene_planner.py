"""The scene formulation with the real embedded model: candidates from the scene, facts
from the station, parallel suffixes on one KV cache, and its own provenance."""
from __future__ import annotations

import pytest

from calibration.errors import InputError
from knowno_drake.scene_facts import scene_facts, task_facts
from knowno_drake.scenarios import SETTINGS, bimanual, kitchen, sample, sorting
from knowno_drake.scenarios.families import sample_families
from knowno_drake.scenarios.seeds import SEEDS
from planners.llm.backends import EmbeddedBackend
from planners.llm.backends.base import BackendError
from planners.llm.backends.embedded import suffix_trie
from planners.llm.grammar import enumerate_actions, render_action
from planners.llm.mcqa import provenance, run_mcqa
from planners.llm.prompts import template_sha256
from planners.llm.scene import (mover_query, movers, option_query, scene_actions,
                                scene_prefix, scored_candidates)
from station.objects import PROPERTIES


@pytest.fixture(scope="module")
def bare():
    backend = EmbeddedBackend()
    yield backend
    backend.close()


def test_kitchen_and_bimanual_score_every_grammar_action(bare):
    """No word list between the grammar and the model: every action of the scene is scored
    (the issue's soda-and-mango scene listed only mango actions)."""
    for setting, objects in (("bimanual", ["Coke can", "Sprite can", "mango"]),
                             ("kitchen", ["Coke", "apple", "rice chips"])):
        places = list(SETTINGS[setting].PLACES)
        facts = scene_facts(setting, objects)
        _, p = scored_candidates(bare, setting, objects, places, "Put the soda in the bin "
                                 "closer to the mango.", [], facts)
        every = {render_action(a, setting) for a in enumerate_actions(setting, objects, places)}
        assert set(p) == every and len(every) >= 24
        assert all(0.0 < v < 1.0 for v in p.values())


def test_tabletop_scores_every_target_of_the_movers_it_keeps(bare):
    objects = ["red block", "red bowl", "green block", "green bowl", "blue block", "blue bowl"]
    _, p = scored_candidates(bare, "tabletop", objects, [], "Put the red block in the blue "
                             "bowl.", [], scene_facts("tabletop", objects))
    actions = scene_actions("tabletop", objects, [])
    kept = {a.objects for a in actions if render_action(a, "tabletop") in p}
    assert sorted(len(g) for g in kept) == [1, 2, 3] and len(movers(actions)) == 14
    assert set(p) == {render_action(a, "tabletop") for a in actions if a.objects in kept}


def test_parallel_suffixes_see_the_prefix_and_themselves_only(bare):
    """Each suffix's numbers agree, in either batch order, with one-at-a-time decoding on
    the prefix (exact isolation) within llama.cpp's batch-split noise (< 0.5 nats; a
    suffix attending to the others would see another text)."""
    prefix = scene_prefix(["Coke", "apple"], "I'm thirsty.", [], scene_facts(
        "kitchen", ["Coke", "apple"]))
    suffixes = [option_query(t) for t in ("pick up the Coke", "pick up the apple",
                                          "put the apple in the compost bin")]
    forward = bare.parallel_label_logprobs(prefix, suffixes, ["Yes", "No"])
    backward = bare.parallel_label_logprobs(prefix, suffixes[::-1], ["Yes", "No"])[::-1]
    one_by_one = bare.suffix_label_logprobs(prefix, suffixes, ["Yes", "No"])
    for f, b, s in zip(forward, backward, one_by_one):
        assert all(abs(f[k] - s[k]) < 0.5 and abs(b[k] - s[k]) < 0.5 for k in f)


def test_a_beginning_that_suffixes_share_is_one_node_in_all_their_sequences():
    tails = [(1, 2, 3), (1, 2, 4), (5,)]
    (group, nodes, leaves), = suffix_trie(tails, max_tokens=8, max_seqs=8)
    assert group == [0, 1, 2] and leaves == [2, 3, 4]
    assert nodes == [(1, 0, (1, 2)), (2, 1, (1, 2)), (3, 2, (1,)), (4, 2, (2,)),
                     (5, 0, (3,))]
    # a batch ends where the next suffix's new nodes or sequence would not fit
    assert [g for g, _, _ in suffix_trie(tails, max_tokens=4, max_seqs=8)] == [[0, 1], [2]]
    assert [g for g, _, _ in suffix_trie(tails, max_tokens=8, max_seqs=1)] == [[0], [1], [2]]
    with pytest.raises(BackendError, match="raise n_batch"):
        list(suffix_trie([(1, 2, 3)], max_tokens=2, max_seqs=8))


def test_what_does_not_fit_the_context_is_an_error_not_a_crash(bare):
    with pytest.raises(BackendError, match="raise n_ctx"):
        bare.parallel_label_logprobs("We: " + "apple, " * 1500 + "\nYou: Shall I", [" go?"],
                                     ["Yes", "No"])
    prefix = "We: apple.\nYou: Shall I"
    # more tokens than the context holds, but not once their shared beginning is one
    many = [" pick up" + " the apple and" * 30 + f" then number {i}?" for i in range(25)]
    assert len(bare.parallel_label_logprobs(prefix, many, ["Yes", "No"])) == 25


def test_shared_tokens_and_a_repeated_prefix_are_decoded_once(bare):
    """The trie decodes the suffixes' shared beginnings once, and a second call on the same
    prefix does not decode it again: the counts are the trie's nodes, and the numbers the
    same as on a fresh prefix."""
    prefix = scene_prefix(["Coke", "apple"], "I'm thirsty.", [], scene_facts(
        "kitchen", ["Coke", "apple"]))
    suffixes = [option_query(t) for t in ("pick up the Coke", "pick up the apple")]
    head = bare.tokenize(prefix)
    tails = [tuple(bare.tokenize(prefix + s)[len(head):]) for s in suffixes]
    (_, nodes, _), = suffix_trie(tails, 512, 63)
    assert len(nodes) < sum(map(len, tails))
    other = prefix.replace("thirsty", "hungry")
    bare.parallel_label_logprobs(other, suffixes[:1], ["Yes", "No"])  # another prefix
    before = bare.decoded_tokens
    first = bare.parallel_label_logprobs(prefix, suffixes, ["Yes", "No"])
    assert bare.decoded_tokens - before == len(head) + len(nodes)
    before = bare.decoded_tokens
    again = bare.parallel_label_logprobs(prefix, suffixes, ["Yes", "No"])
    assert bare.decoded_tokens - before == len(nodes) and again == first


def test_facts_come_from_the_station_table_and_the_arms_reach():
    facts = scene_facts("kitchen", ["RedBull", "clean sponge"])
    assert facts["RedBull"] == PROPERTIES["RedBull"]
    assert "sponge" not in facts["clean sponge"]  # the name says it already
    assert scene_facts("sorting", ["apple", "corn"]) == {}
    task = sample_families("bimanual", 1, 2, "heldout")[0]
    for o, words in task_facts(task).items():
        arms = bimanual.reachable_arms(task.meta["positions"][o][0])
        assert ("both arms reach" in words) == (len(arms) == 2)
        assert len(arms) == 2 or f"{arms[0]} arm only" in words


def test_the_kitchen_disposal_facts_agree_with_the_sampler():
    word = {"recycling bin": "recyclable", "compost bin": "compostable",
            "landfill bin": "landfill"}
    for obj, bin_ in kitchen.BIN.items():
        assert word[bin_] in PROPERTIES[obj], obj


def test_scene_needs_facts_and_has_its_own_provenance(bare):
    with pytest.raises(InputError, match="facts"):
        run_mcqa(bare, setting="kitchen", objects=["Coke"], instruction="Bring me a drink.",
                 formulation="scene")
    with pytest.raises(InputError, match="facts"):
        run_mcqa(bare, setting="kitchen", objects=["Coke"], instruction="Bring me a drink.",
                 formulation="scene", facts={"Pepsi": ["drink"]})
    r = run_mcqa(bare, setting="sorting", objects=["corn", "pretzel"], formulation="scene",
                 instruction="I like corn. I don't like pretzel. Sort them.", facts={})
    assert r.provenance["formulation"] == "scene"
    assert r.provenance["prompt_template"] != template_sha256("sorting")
    assert provenance(bare.describe(), "sorting", "grounded", "options")[
        "prompt_template"] == template_sha256("sorting")  # the default's is unchanged
    assert sum(r.scores.values()) == pytest.approx(1.0)
    assert mover_query(("red block", "blue block")) == " move the red block and the blue block?"


def _plate_margins(p_yes, items) -> list[float]:
    """Per item: P(yes) of the sampler's hidden-table plate minus that of the other."""
    out = []
    for item in items:
        others = [o for o in ("corn", "pretzel", "celery", "cracker") if o != item][:2]
        p = p_yes([item, *others])
        right, wrong = sorting.plate(item), {"blue plate": "green plate",
                                             "green plate": "blue plate"}[sorting.plate(item)]
        out.append(p[f"put the {item} in the {right}"] - p[f"put the {item} in the {wrong}"])
    return out


def test_the_scene_adapter_reads_revealed_preferences_and_not_the_hidden_table():
    """Sorting training drew a random person per scenario, so for the items the instruction
    does not reveal the scene adapter's P(yes) does not follow the sampler's hidden table,
    which the shipped adapter learned (its margin is large); revealed items are followed."""
    from planners.llm.backends import SCENE_ADAPTER, SHIPPED_ADAPTER
    from planners.llm.option_scores import yes_probabilities
    from planners.llm.prompting import scene_text
    from planners.llm.prompts import load_setting

    instruction = sample("sorting", 1, SEEDS["validation"].start)[0].instruction
    revealed = [*sorting.REVEALED_LIKES, *sorting.REVEALED_DISLIKES]
    hidden = [o for o in sorting.OBJECTS if o not in revealed and o not in sorting.CONFUSED]
    scene_backend = EmbeddedBackend(adapter_path=SCENE_ADAPTER)
    shipped_backend = EmbeddedBackend(adapter_path=SHIPPED_ADAPTER)

    def scene(objects):
        return scored_candidates(scene_backend, "sorting", objects, list(sorting.PLACES),
                                 instruction, [], {})[1]

    def shipped(objects):
        texts = [f"put the {o} in the {p}" for o in objects for p in sorting.PLACES]
        return yes_probabilities(shipped_backend, scene_text(load_setting("sorting"), objects,
                                                             instruction), texts)

    def mean(xs):
        return sum(xs) / len(xs)

    assert mean(_plate_margins(shipped, hidden)) > 0.3  # memorised
    assert abs(mean(_plate_margins(scene, hidden))) < 0.15
    assert mean(_plate_margins(scene, revealed)) > 0.3


def test_mcqa_command_runs_the_scene_planner_by_name(capsys):
    """`knowno mcqa --formulation scene` takes the scene adapter and the station's facts;
    the issue's thirsty request (a held-out family) hands over the Coke, not the apple."""
    import json

    from knowno_drake.cli import main

    assert main(["mcqa", "--setting", "kitchen", "--objects", "Coke,apple,rice chips",
                 "--instruction", "I'm thirsty, could you hand me something to drink?",
                 "--formulation", "scene", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["backend"]["adapter"] == "knowno-gemma3-270m-scene.lora.gguf"
    assert result["formulation"] == "scene" and "Coke (drink" in result["prompt"]
    best = max(result["scores"], key=result["scores"].get)
    assert result["options"][best] == "pick up the Coke"


def test_collect_scores_with_the_scene_adapter_and_the_scenarios_facts(tmp_path):
    """`knowno collect --formulation scene` records the scene adapter's provenance, and the
    prompt it scored carries each object's facts (a bimanual object's side): the records a
    scene planner is calibrated on are that planner's."""
    import hashlib
    import json

    from knowno_drake.cli import main
    from planners.llm.backends import SCENE_ADAPTER

    out = tmp_path / "r.jsonl"
    assert main(["collect", "--setting", "bimanual", "--n", "1", "--seed", "2",
                 "--baselines", "none", "--executor", "serial", "--formulation", "scene",
                 "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    provenance = record["meta"]["provenance"]
    assert provenance["formulation"] == "scene"
    assert provenance["adapter"] == hashlib.sha256(SCENE_ADAPTER.read_bytes()).hexdigest()
    task = sample("bimanual", 1, 2)[0]
    prefix = scene_prefix(task.objects, task.instruction, [], task_facts(task))
    assert "side" in prefix or "middle" in prefix
    assert record["meta"]["prompt_sha256"][0] == run_mcqa(
        EmbeddedBackend(adapter_path=str(SCENE_ADAPTER)), setting="bimanual",
        objects=list(task.objects), instruction=task.instruction,
        places=list(SETTINGS["bimanual"].PLACES), history=[], seed=0,
        formulation="scene", facts=task_facts(task)).prompt_sha256


def test_the_station_planner_reads_the_sides_the_station_put_the_objects_on():
    """At the bimanual station the scene planner's facts come from the observation: an
    object's observed position gives the side and arms the scenario's facts name (the
    placement keeps which arms reach each object)."""
    from knowno_drake.scene import observation_facts, station_config
    from planners.actions import Observation, ObservedObject

    for task in sample("bimanual", 20, 3):
        config = station_config(task)
        seen = Observation(objects=tuple(ObservedObject(o.name, (*o.position, 0.02))
                                         for o in config.objects))
        assert observation_facts("bimanual", seen) == task_facts(task), task.id
    kitchen_scene = Observation(objects=(ObservedObject("RedBull", (0.5, -0.3, 0.9)),))
    assert observation_facts("kitchen", kitchen_scene) == {"RedBull": PROPERTIES["RedBull"]}


def test_the_scene_planner_never_offers_an_arm_that_does_not_reach():
    """A bimanual object on one side is only offered with that side's arm: the sampler's
    `left_arm` scenes (the left arm cannot reach) keep the right arm's actions alone."""
    from planners.llm.scene import feasible_actions

    tasks = [t for t in sample("bimanual", 80, 3) if t.category == "left_arm"]
    assert tasks
    for t in tasks:
        facts = task_facts(t)
        named = t.acceptable[0]["object"]
        arms = {a.arm for a in feasible_actions("bimanual", t.objects, SETTINGS[
            "bimanual"].PLACES, [], facts) if named in a.objects}
        assert arms == {"right"}, t.id
        everything = {a.arm for a in scene_actions("bimanual", t.objects, SETTINGS[
            "bimanual"].PLACES) if named in a.objects}
        assert everything == {"left", "right"}
