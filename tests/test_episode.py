"""Episodes through the real station physics: the planner's choice ends up in the bin, and a
failed motion plan ends the episode as a report. The LLM's answer is fixed here (a real
MCQAResult with chosen scores) so that these tests check the Diagram, not the model."""
from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from calibration.errors import InputError
from conftest import make_artifact
from planners.actions import Action
from planners.llm.grammar import render_action
from planners.llm.mcqa import MCQAResult
from planners.llm.questions import help_question
from station.layout import station
from knowno_drake.demo import EPSILON, SETTINGS, load_calibration
from knowno_drake.episode import run_episode
from knowno_drake.scenarios.base import Task

NOT_LISTED = "an option not listed here"


def fixed_mcqa(options: dict[str, Action | None], scores: dict[str, float]):
    texts = {k: render_action(a, "bimanual") if a else NOT_LISTED for k, a in options.items()}
    result = MCQAResult(setting="bimanual", prompt="fixed", prompt_sha256=hashlib.sha256(b"fixed").hexdigest(),
                        options=texts, actions=dict(options), not_listed="E", scores=scores,
                        options_mode="fixed")
    calls = []

    def mcqa(**kw):
        calls.append(kw)
        return result
    return mcqa, calls


SCENARIO = Task(id="test-bin", setting="bimanual", objects=("Coke can", "mango", "red block"),
                    instruction="Put the Coke can in the bin.",
                    acceptable=[{"object": "Coke can", "target": "left bin"}], category="closer_bin",
                    meta={"positions": {"Coke can": [-0.2, 0.4], "mango": [0.3, 0.4], "red block": [0.25, 0.55]}})


def test_asked_episode_puts_the_object_in_the_expected_bin():
    options = {"A": Action(("Coke can",), "right bin", "right"), "B": Action(("Coke can",), "left bin", "left"),
               "C": Action(("mango",), "left bin", "left"), "D": Action(("Coke can",), "hand-over", "left"),
               "E": None}
    mcqa, calls = fixed_mcqa(options, {"A": 0.4, "B": 0.35, "C": 0.1, "D": 0.1, "E": 0.05})
    r = run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question)
    assert [d.prediction_set for d in r.decisions] == [("A", "B")] and r.asked
    (query, answer), = r.answers
    assert query.ranked == ("A", "B") and answer.label == "B"  # the acceptable one, not the top one
    assert calls[0]["objects"] == list(SCENARIO.objects) and "left bin" in calls[0]["places"]
    assert r.finish_reason == "all steps done" and r.plan_success and r.task_success
    left_bin = station("bimanual").place("left bin").position
    x, y, z = r.final_positions["Coke can"]
    assert abs(x - left_bin[0]) < 0.14 and abs(y - left_bin[1]) < 0.14 and z < 0.15
    assert r.plans[0].robot == "iiwa_left" and r.timings["plan_s"] > 0
    assert r.record.steps[0].true == ["B"] and r.record.meta["decisions"][0]["answer"] == "B"


def test_failed_plan_is_reported_not_raised():
    # The singleton set names the right arm, which cannot reach the left bin.
    options = {"A": Action(("Coke can",), "left bin", "right"), "B": Action(("mango",), "right bin", "right"),
               "C": Action(("red block",), "right bin", "right"), "D": Action(("mango",), "hand-over", "right"),
               "E": None}
    mcqa, _ = fixed_mcqa(options, {"A": 0.8, "B": 0.05, "C": 0.05, "D": 0.05, "E": 0.05})
    r = run_episode(SCENARIO, artifact=make_artifact(0.5), mcqa=mcqa, question=help_question)
    assert not r.asked and r.plans[0].success is False and r.plans[0].reason == "unreachable"
    assert r.finish_reason.startswith("execution failed: unreachable")
    assert r.decisions[0].outcome.startswith("failed: unreachable")
    assert r.plan_success and not r.task_success  # an acceptable plan that the robot could not carry out
    assert np.allclose(r.final_positions["Coke can"][:2], (0.45, 0.2), atol=0.01)  # never moved


def test_demo_refuses_records_of_another_planner(tmp_path):
    """The demo calibrates on the shipped records only when they were scored by the planner
    it runs: same model, adapter, prompts, options mode and formulation."""
    from planners.llm.mcqa import provenance

    described = {"backend": "embedded", "model_sha256": "a" * 64, "adapter_sha256": "b" * 64}
    for setting in SETTINGS:
        meta = {"provenance": {**provenance(described, setting, "grounded", "options"),
                               "code": {"version": "0", "commit": "c" * 40, "dirty": False}}}
        lines = [json.dumps({"id": f"{setting}-{i}", "steps": [{"scores": {"A": 0.9, "B": 0.1},
                 "true": ["A" if i % 7 else "B"]}], "meta": meta}) for i in range(60)]
        (tmp_path / f"{setting}-cal.jsonl").write_text("\n".join(lines) + "\n")
    artifacts = load_calibration(described, directory=tmp_path)
    assert set(artifacts) == set(SETTINGS) and artifacts["bimanual"].epsilon == EPSILON
    for other in ({**described, "adapter_sha256": None}, {**described, "model_sha256": "f" * 64}):
        with pytest.raises(InputError, match="differs"):
            load_calibration(other, directory=tmp_path)
    for setting in SETTINGS:  # the scene planner's file holding the options planner's records
        (tmp_path / f"{setting}-cal-scene.jsonl").write_bytes(
            (tmp_path / f"{setting}-cal.jsonl").read_bytes())
    with pytest.raises(InputError, match="differs"):
        load_calibration(described, directory=tmp_path, formulation="scene")
    with pytest.raises(InputError, match="no calibration records .* --formulation letters"):
        load_calibration(described, directory=tmp_path, formulation="letters")


def test_bimanual_scenes_become_stations_without_overlaps():
    """The sampler draws positions independently; the station moves objects off each
    other, keeping which arms reach each one (what the instructions are about)."""
    from station.scenario import placements
    from knowno_drake.scene import station_config
    from knowno_drake.scenarios import get_setting, sample

    arms, moved = get_setting("bimanual").reachable_arms, 0
    for s in sample("bimanual", 200, 0):
        placed = {p.spec.name: p.position for p in placements(station_config(s))}
        for name, (across, away) in s.meta["positions"].items():
            assert arms(-placed[name][1]) == arms(across)
            moved += abs(placed[name][0] - (0.38 + (away - 0.3) * 0.7)) > 1e-9
    assert moved  # bimanual-0-5, -0-11 and others overlap as sampled


def test_diverging_simulation_is_a_failed_episode_not_an_exception():
    """Drake raises a RuntimeError out of AdvanceTo when the physics diverges (a non-finite
    state); an episode reports it as its finish, fails the task, and still has its record.
    The error comes from inside the Diagram here, from the person's answer."""
    from knowno_drake.human import HumanSystem

    class Diverging(HumanSystem):
        def answer(self, query):
            raise RuntimeError("MultibodyPlant's state is not finite\n(details)")

    options = {"A": Action(("Coke can",), "right bin", "right"), "B": Action(("Coke can",), "left bin", "left"),
               "C": Action(("mango",), "left bin", "left"), "D": Action(("Coke can",), "hand-over", "left"),
               "E": None}
    mcqa, _ = fixed_mcqa(options, {"A": 0.4, "B": 0.35, "C": 0.1, "D": 0.1, "E": 0.05})
    r = run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question, human=Diverging())
    assert r.finish_reason == "simulation failed: MultibodyPlant's state is not finite"
    assert r.asked and not r.task_success and not r.plans
