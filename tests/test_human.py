"""The humans: appendix A4's choice rule, the one reader of typed answers, and the systems in a Diagram."""
from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from planners.actions import Action, Observation, ObservedObject
from planners.llm.grammar import render_action
from knowno_drake.human import (ConsoleHuman, ScriptedHuman, SimulatedHuman, acceptable_labels,
                                read_typed_action, simulated_choice)
from knowno_drake.planner_system import HelpQuery

ACTIONS = {"A": Action(("Coke can",), "hand-over", "left"), "B": Action(("Coke can",), "hand-over", "right"),
           "C": Action(("mango",), "left bin", "left"), "D": None, "E": Action(("Coke can",), "left bin", "left")}
OPTIONS = {k: (render_action(a, "bimanual") if a else "an option not listed here") for k, a in ACTIONS.items()}


def query(ranked, qid=7) -> HelpQuery:
    return HelpQuery(id=qid, step=0, question="?", ranked=tuple(ranked), options=tuple(OPTIONS.items()),
                     actions=tuple(ACTIONS.items()), not_listed="D")


def test_picks_the_highest_ranked_acceptable_option():
    ok = [{"object": "Coke can", "target": "hand-over"}]  # either arm is fine
    assert simulated_choice(query(["C", "B", "A"]), ok).label == "B"
    assert simulated_choice(query(["A", "B"]), ok).label == "A"


def test_halts_when_no_acceptable_option_is_offered():
    ok = [{"object": "Coke can", "target": "hand-over", "arm": "right"}]
    resp = simulated_choice(query(["A", "C", "D"]), ok)  # B is acceptable but not in the set
    assert resp.halt and resp.label is None and resp.query_id == 7


def test_supplies_the_action_when_not_listed_is_true():
    ok = [{"object": "mango", "target": "pick-up", "arm": "right"}]
    assert acceptable_labels(ACTIONS, "D", ok) == ["D"]
    resp = simulated_choice(query(["C", "D"]), ok)
    assert resp.label == "D" and resp.action == Action(("mango",), "pick-up", "right")


def test_not_listed_is_false_when_a_listed_option_is_acceptable():
    ok = [{"object": "Coke can", "target": "left bin"}]  # E is listed but not in the set
    assert simulated_choice(query(["D", "C"]), ok).halt


def _answer_in_diagram(human, queries):
    b = DiagramBuilder()
    h = b.AddSystem(human)
    src = b.AddSystem(ConstantValueSource(AbstractValue.Make(queries[0])))
    b.Connect(src.get_output_port(), h.GetInputPort("help_query"))
    if h.HasInputPort("observation"):
        seen = Observation(tuple(ObservedObject(n, (0.4, 0.0, 0.02)) for n in ("Coke can", "mango")))
        b.Connect(b.AddSystem(ConstantValueSource(AbstractValue.Make(seen))).get_output_port(),
                  h.GetInputPort("observation"))
    sim = Simulator(b.Build())
    ctx = h.GetMyContextFromRoot(sim.get_mutable_context())
    sim.AdvanceTo(0.2)
    first = h.GetOutputPort("human_response").Eval(ctx)
    return first, h.answers


def test_systems_answer_each_query_once():
    ok = [{"object": "Coke can", "target": "hand-over", "arm": "right"}]
    resp, answers = _answer_in_diagram(SimulatedHuman(lambda done: ok), [query(["A", "B"])])
    assert resp.label == "B" and len(answers) == 1  # answered once over four update events
    resp, _ = _answer_in_diagram(ScriptedHuman([Action(("mango",), "pick-up")]), [query(["A", "B"])])
    assert resp.action == Action(("mango",), "pick-up") and resp.label == "D"



def console(*typed):
    """The answer a ConsoleHuman reads from ``typed`` lines, and what it said."""
    lines, said = iter(typed), []
    human = ConsoleHuman(setting="bimanual", places=("left bin", "hand-over"), read=lambda prompt: next(lines),
                         write=said.append)
    resp, _ = _answer_in_diagram(human, [query(["A", "B"])])
    return resp, said


def test_the_console_reads_labels_and_typed_actions_by_the_scenes_grammar():
    resp, said = console("nonsense", "mango -> pick-up", "put the banana in the left bin", " b ")
    assert resp.label == "B" and sum("Refused" in s for s in said) == 3  # the old arrow syntax too
    resp, _ = console("put the mango in the hand-over with the right arm")
    assert resp.label == "D" and resp.action == Action(("mango",), "hand-over", "right")
    resp, _ = console("Put the Coke can in the left bin with the left arm.")
    assert resp.label == "E" and resp.action is None  # a listed option, typed out
    assert console("q")[0].halt and console("")[0].halt


def test_typed_actions_are_read_by_the_grammar_of_the_scene():
    from knowno_drake.meshcat_human import named_objects

    scene = {"setting": "bimanual", "objects": ("Coke can", "mango"), "places": ("left bin", "hand-over")}
    q = query(["A", "C"])
    listed, why = read_typed_action("Put the Coke can in the left bin with the left arm.", q, **scene)
    assert listed.label == "E" and listed.action is None and why == ""  # it is option E
    unlisted, _ = read_typed_action("put the mango in the hand-over with the right arm", q, **scene)
    assert unlisted.label == "D" and unlisted.action == Action(("mango",), "hand-over", "right")
    for bad in ["", "   ", "put the banana in the left bin", "put the Coke can in the right bin",
                "__import__('os').system('ls')", "put the Coke can\nin the left bin", "x" * 300]:
        resp, why = read_typed_action(bad, q, **scene)
        assert resp is None and why, bad
    assert named_objects(q, scene["objects"]) == ["Coke can", "mango"]


def test_help_page_takes_typed_answers_only_from_itself():
    import json
    import urllib.error
    import urllib.request

    from pydrake.geometry import Meshcat

    from knowno_drake.meshcat_human import HelpPage

    def post(url, body):
        req = urllib.request.Request(url + "answer", data=json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"})
        try:
            return urllib.request.urlopen(req, timeout=10).status
        except urllib.error.HTTPError as e:
            return e.code

    with HelpPage(Meshcat()) as page:
        html = urllib.request.urlopen(page.url, timeout=10).read().decode()
        token = html.split('token: "')[1].split('"')[0]
        assert post(page.url, {"query": 7, "text": "x"}) == 403  # another site cannot answer
        assert post(page.url, {"query": 7, "text": "x", "token": "guess"}) == 403
        assert post(page.url, {"query": "seven", "text": "x", "token": token}) == 400
        assert page.typed.empty()
        assert post(page.url, {"query": 7, "text": "put the mango in the left bin", "token": token}) == 202
        assert page.typed.get_nowait() == (7, "put the mango in the left bin")
