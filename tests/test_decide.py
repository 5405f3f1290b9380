"""The one decision rule: online (the KnowNoPlanner LeafSystem in a Diagram) and offline
(the judges of calibration.methods) decide alike on the shipped records; artifacts apply
only to the scores they were fitted on."""
from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from calibration.conformal import CalibrationArtifact, ConformalCalibrator
from calibration.errors import InputError
from calibration.methods import ConformalRule, Scores, act_or_ask, decide, make_rule, judge
from calibration.records import Record, Step, load_records
from conftest import make_artifact
from planners.actions import Action, Observation, ObservedObject
from planners.llm.mcqa import MCQAResult
from planners.llm.questions import help_question
from knowno_drake.planner_system import KnowNoPlanner, PlannerConfig

RECORDS = Path(__file__).resolve().parent.parent / "data" / "records"
PER_SETTING = 200


def test_act_or_ask():
    actions = {"A": "a", "B": "b", "C": None, "E": None}  # C does not parse, E is "not listed"
    assert act_or_ask(["A"], actions).chosen == "A" and not act_or_ask(["A"], actions).help
    for pred, why in ((["E"], "not an action"), (["C"], "not an action"), (["A", "B"], "2 options"),
                      ([], "empty set")):
        d = act_or_ask(pred, actions)
        assert d.help and d.chosen is None and why in d.why
    assert act_or_ask(None, {}).help and not act_or_ask(None, {}, act="A").help


def test_an_artifact_applies_only_to_its_score_field():
    scores = {"A": 0.9, "B": 0.1}
    assert decide(Scores("scores", scores), make_artifact(), {"A": 1, "B": 1}).chosen == "A"
    with pytest.raises(InputError, match="fitted on 'rawprob' scores, not 'scores'"):
        decide(Scores("scores", scores), make_artifact(method="rawprob", score_field="rawprob"), {})
    with pytest.raises(ValueError, match="not the field of method 'knowno'"):
        make_artifact(score_field="perplexity")
    old = make_artifact(method="perplexity").model_dump()  # written before score_field existed
    del old["score_field"]
    assert CalibrationArtifact.model_validate(old).score_field == "perplexity"


def test_an_unparsed_singleton_asks_offline_too():
    step = Step(scores={"A": 0.9, "B": 0.05, "E": 0.05}, true=["B"], not_listed="E",
                actions={"A": None, "B": {"objects": ["x"], "target": "y"}, "E": None})
    cal = Record(id="c", steps=[step.model_copy(update={"true": ["A"]})])
    rule = make_rule("knowno", epsilon=0.3, calibration=[cal] * 5)
    o = judge(Record(id="r", steps=[step]), rule)
    assert o.steps[0].set == ("A",) and o.help and "not an action" in o.steps[0].why
    assert not o.plan_success  # the human finds no acceptable option in {A}


def _mcqa_result(setting: str, step: Step) -> MCQAResult:
    actions = {k: None if a is None else Action(tuple(a.objects), a.target, a.arm)
               for k, a in step.actions.items()}
    return MCQAResult(setting=setting, prompt="", prompt_sha256=hashlib.sha256(b"").hexdigest(),
                      options=step.options, actions=actions, not_listed=step.not_listed,
                      scores=step.scores, options_mode="grounded")


class OnlinePlanner:
    """The KnowNoPlanner in a Diagram; its MCQA answers with the recorded step."""

    def __init__(self, setting: str, art: CalibrationArtifact, group: str | None = None):
        self.current = None
        b = DiagramBuilder()
        cfg = PlannerConfig(setting=setting, artifact=art, mcqa=lambda **kw: self.current,
                            question=help_question, group=group)
        self.planner = b.AddSystem(KnowNoPlanner(cfg))
        obs = Observation((ObservedObject("x", (0.4, 0.0, 0.02)),))
        for port, value in (("observation", obs), ("instruction", "recorded")):
            src = b.AddSystem(ConstantValueSource(AbstractValue.Make(value)))
            b.Connect(src.get_output_port(), self.planner.GetInputPort(port))
        self.diagram = b.Build()

    def decide(self, setting: str, step: Step):
        self.current = _mcqa_result(setting, step)
        sim = Simulator(self.diagram)
        ctx = self.planner.GetMyContextFromRoot(sim.get_mutable_context())
        for port in ("human_response", "execution_status"):
            self.planner.GetInputPort(port).FixValue(ctx, AbstractValue.Make(None))
        sim.AdvanceTo(0.01)
        state = self.planner.planner_state(ctx)
        d, = state.decisions
        return d.prediction_set, d.asked, None if d.asked else state.action.label


def _without_top_action(r: Record) -> Record:
    """The record with its top option unparsed (its action None), as an LLM option that
    does not parse would be."""
    steps = []
    for s in r.steps:
        top = max(s.scores, key=s.scores.get)
        steps.append(s.model_copy(update={"actions": {**s.actions, top: None}}))
    return r.model_copy(update={"steps": steps})


@pytest.mark.parametrize("method", ["knowno", "risk"])
@pytest.mark.parametrize("setting", ["tabletop", "bimanual", "kitchen", "sorting"])
def test_online_and_offline_decide_alike(setting, method):
    records = load_records(RECORDS / f"{setting}-cal.jsonl")[:PER_SETTING]
    art = ConformalCalibrator(0.15, method=method).fit(records)
    online, rule = OnlinePlanner(setting, art), ConformalRule(art)
    cases = [r if i % 3 else _without_top_action(r) for i, r in enumerate(records)]
    kinds = set()
    for r in cases:
        for step in r.steps:
            offline = rule.decide(step)
            assert online.decide(setting, step) == (offline.set, offline.help, offline.chosen), r.id
            kinds.add((offline.help, offline.why))
    assert (True, "one option, which is not an action") in kinds and len(cases) >= 200
    if method == "knowno":
        assert (False, "one option, an action") in kinds
    else:  # acting alone on the top score, as in calibration.methods.decide
        assert art.act_threshold is not None
        assert any(not asked and why.endswith(f">= tau {art.act_threshold:.3g}") for asked, why in kinds)


def test_the_planner_system_decides_with_its_episodes_group():
    cal, test = load_records(RECORDS / "kitchen-cal.jsonl"), load_records(RECORDS / "kitchen-test.jsonl")
    art = ConformalCalibrator(0.25, 0.05, by="category").fit(cal)
    rule = ConformalRule(art)
    differs = 0
    for r in test[:60]:
        online = OnlinePlanner("kitchen", art, group=r.meta["category"])
        d = rule.decide(r.steps[0], r)
        assert online.decide("kitchen", r.steps[0]) == (d.set, d.help, d.chosen), r.id
        differs += d != ConformalRule(art).decide(r.steps[0])  # without the group
    assert differs > 0
