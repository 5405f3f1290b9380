"""KnowNoPlanner as a LeafSystem in a real Diagram: with the real embedded model and a fixed
calibration it decides as the shipped records say: asks or acts;
its state machine carries multi-step history, answers and failures, and logs records."""
from __future__ import annotations

from pathlib import Path

import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from calibration.conformal import ConformalCalibrator
from calibration.records import Record, load_records
from planners.actions import Action, Observation, ObservedObject
from planners.llm.grammar import render_action
from planners.llm.questions import help_question
from knowno_drake.planner_system import backend_mcqa
from knowno_drake.human import ScriptedHuman
from knowno_drake.planner_system import (ExecutionStatus, KnowNoPlanner, PlannerConfig,
                                         decisions_to_record)
from knowno_drake.scenarios.seeds import scenario_seed
from knowno_drake.scenarios import get_setting, sample
from conftest import make_artifact
from test_episode import fixed_mcqa


class Harness:
    """Planner + scripted human in a Diagram; the executive's status is set by the test."""

    def __init__(self, cfg: PlannerConfig, objects, instruction: str, script=()):
        b = DiagramBuilder()
        self.planner = b.AddSystem(KnowNoPlanner(cfg))
        self.human = b.AddSystem(ScriptedHuman(script))
        obs = Observation(tuple(ObservedObject(o, (0.4, 0.1 * i, 0.02)) for i, o in enumerate(objects)))
        for port, value in (("observation", obs), ("instruction", instruction)):
            src = b.AddSystem(ConstantValueSource(AbstractValue.Make(value)))
            b.Connect(src.get_output_port(), self.planner.GetInputPort(port))
        b.Connect(self.planner.GetOutputPort("help_query"), self.human.GetInputPort("help_query"))
        b.Connect(self.human.GetOutputPort("human_response"), self.planner.GetInputPort("human_response"))
        self.sim = Simulator(b.Build())
        self.ctx = self.planner.GetMyContextFromRoot(self.sim.get_mutable_context())
        self.report(None)

    def report(self, status: ExecutionStatus | None):
        self.planner.GetInputPort("execution_status").FixValue(self.ctx, AbstractValue.Make(status))

    def advance(self, dt: float = 0.25):
        self.sim.AdvanceTo(self.sim.get_context().get_time() + dt)
        return (self.planner.GetOutputPort("action").Eval(self.ctx),
                self.planner.GetOutputPort("help_query").Eval(self.ctx), self.planner.planner_state(self.ctx))


# --- with the real embedded model --------------------------------------------------------
# The shipped planner in the Diagram decides exactly what the shipped calibration records
# say (same scenario, same MCQA seed): CP at the demo's level asks where the record's set
# is not one actionable option and acts where it is. The scenarios are the first of each
# kind among the kitchen calibration records, so no model output is hard-coded here.
CAL = load_records(Path(__file__).resolve().parent.parent / "data" / "records" / "kitchen-cal.jsonl")
ARTIFACT = ConformalCalibrator(0.15, 0.01).fit(CAL)


@pytest.fixture(scope="module")
def llm(tuned_backend):
    return backend_mcqa(tuned_backend)


def first_record(asks: bool):
    for r in CAL:
        step = r.steps[0]
        pred = ARTIFACT.prediction_set(step.scores)
        if (len(pred) != 1 or pred == [step.not_listed]) == asks:
            return r
    pytest.fail(f"no kitchen calibration record that {'asks' if asks else 'acts'}")


def decide_in_diagram(mcqa, record):
    s = next(s for s in sample("kitchen", len(CAL), 0) if s.id == record.id)
    cfg = PlannerConfig(setting="kitchen", artifact=ARTIFACT, mcqa=mcqa, question=help_question,
                        places=get_setting("kitchen").PLACES, seed=scenario_seed(0, s.id))
    return Harness(cfg, s.objects, s.instruction).advance(0.01)


def test_ambiguous_instruction_gets_a_help_query(llm):
    record = first_record(asks=True)
    action, query, state = decide_in_diagram(llm, record)
    d, = state.decisions
    assert d.mcqa.scores == pytest.approx(record.steps[0].scores, abs=1e-9)  # online = offline
    assert action is None and query is not None and d.asked and state.phase == "asking"
    scores = d.mcqa.scores
    assert list(query.ranked) == sorted((k for k in scores if scores[k] >= 1 - ARTIFACT.qhat),
                                        key=lambda k: -scores[k])
    assert query.question.endswith("?")
    assert dict(query.options) == d.mcqa.options and query.not_listed == d.mcqa.not_listed


def test_unambiguous_instruction_gets_an_action(llm):
    record = first_record(asks=False)
    action, query, state = decide_in_diagram(llm, record)
    d, = state.decisions
    assert d.mcqa.scores == pytest.approx(record.steps[0].scores, abs=1e-9)
    assert query is None and action is not None and not d.asked and d.prediction_set == (action.label,)
    assert action.action == d.mcqa.actions[action.label] and state.phase == "acting"
    assert d.llm_s > 0 and d.cp_s < d.llm_s


# --- the state machine, with a fixed MCQA answer ----------------------------------------
BIMANUAL_OBJECTS = ("Coke can", "mango", "red block")
OPTIONS = {"A": Action(("mango",), "left bin", "left"), "B": Action(("mango",), "right bin", "right"),
           "C": Action(("red block",), "left bin", "left"), "D": Action(("Coke can",), "hand-over", "left"),
           "E": None}
SCORES = {"A": 0.45, "B": 0.4, "C": 0.05, "D": 0.05, "E": 0.05}


def fixed_config(qhat: float, steps: int):
    mcqa, calls = fixed_mcqa(OPTIONS, SCORES)
    return PlannerConfig(setting="bimanual", artifact=make_artifact(qhat), mcqa=mcqa, question=help_question,
                         max_steps=steps, seed=5), calls


def test_answer_then_next_step_with_history_then_done():
    cfg, calls = fixed_config(qhat=0.7, steps=2)  # set {A, B}: ask
    h = Harness(cfg, BIMANUAL_OBJECTS, "Sort the things.", script=["B", Action(("Coke can",), "pick-up", "left")])
    action, query, state = h.advance()
    assert query is None and action.label == "B" and action.asked and state.phase == "acting"
    h.report(ExecutionStatus(action.id, "running"))
    assert h.advance()[2].phase == "acting"
    h.report(ExecutionStatus(action.id, "done"))
    second, query, state = h.advance()
    assert [c["history"] for c in calls] == [(), (OPTIONS["B"],)] and [c["seed"] for c in calls] == [5, 6]
    assert second.action == Action(("Coke can",), "pick-up", "left") and second.label is None  # unlisted
    h.report(ExecutionStatus(second.id, "done"))
    action, query, state = h.advance()
    assert action is None and state.phase == "finished" and state.finish_reason == "all steps done"
    assert [d.outcome for d in state.decisions] == ["done", "done"]
    rec = decisions_to_record(state.decisions, id="t", true_labels=lambda d: ["B"] if d.step == 0 else ["E"])
    line = Record.model_validate_json(rec.to_json_line())
    assert [s.true for s in line.steps] == [["B"], ["E"]]
    assert [m["answer"] for m in line.meta["decisions"]] == ["B", "unlisted: " + render_action(second.action, "bimanual")]


def test_halt_and_failure_finish_the_episode():
    cfg, _ = fixed_config(qhat=0.7, steps=1)
    h = Harness(cfg, BIMANUAL_OBJECTS, "Do it.", script=[None])
    action, query, state = h.advance()
    assert state.phase == "finished" and state.decisions[0].outcome == "halted" and action is None
    cfg, _ = fixed_config(qhat=0.58, steps=3)  # set {A}: act alone
    h = Harness(cfg, BIMANUAL_OBJECTS, "Do it.")
    action, _, state = h.advance()
    assert not action.asked and action.label == "A"
    h.report(ExecutionStatus(action.id, "failed", "dropped object"))
    _, _, state = h.advance()
    assert state.phase == "finished" and state.finish_reason == "execution failed: dropped object"
    assert state.decisions[0].outcome == "failed: dropped object" and len(state.decisions) == 1
