"""Physics of given actions in the real station, judged from the final state; the execution
cache runs each distinct (scenario, actions, seed) once and resumes."""
from __future__ import annotations

import json

import pytest

from planners.actions import Action
from conftest import judge
from knowno_drake.execute import ExecTask, ExecutionCache, execute
from knowno_drake.scenarios.base import Task
from knowno_drake.executors import make_executor
from test_episode import SCENARIO  # Coke can at the left, asked for the left bin

TO_BIN = Action(("Coke can",), "left bin", "left")
HAND_OVER = Action(("Coke can",), "hand-over", "left")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("exec") / "executions.jsonl"
    c = ExecutionCache(path)
    calls = []
    tasks = [ExecTask(SCENARIO, (TO_BIN,), 0), ExecTask(SCENARIO, (HAND_OVER,), 0),
             ExecTask(SCENARIO, (TO_BIN,), 0)]
    c.run(tasks, make_executor("serial"), calls.append)
    assert calls == [0, 1, 1]  # the repeated task ran once
    return c, tasks


def test_an_object_put_in_the_bin_is_in_the_bin(cache):
    c, (to_bin, _, _) = cache
    state = c.state(to_bin)
    assert state.completed and judge.goal_reached(SCENARIO, to_bin.actions, state, to_bin.seed)
    assert not judge.state_satisfies(state, {"object": "Coke can", "target": "right bin"})


def test_an_object_held_out_is_not_in_the_bin(cache):
    c, (_, held, _) = cache
    state = c.state(held)
    assert state.completed and state.objects["Coke can"].held_by == "left"
    assert judge.state_satisfies(state, {"object": "Coke can", "target": "hand-over"})
    assert not judge.goal_reached(SCENARIO, held.actions, state, held.seed)  # the scenario asks for the bin


def test_the_cache_resumes_without_simulating(cache):
    c, tasks = cache
    again, calls = ExecutionCache(c.path), []
    again.run(tasks, make_executor("serial"), calls.append)
    assert calls == [2] and len(c.path.read_text().splitlines()) == 2
    row = json.loads(c.path.read_text().splitlines()[0])
    assert set(row["code"]) == {"version", "commit", "dirty"} and row["seed"] == 0


# The grasp follows the object's shape: a bowl is sucked at its inner bottom, a banana is
# taken across its narrow side (the fingers would land on it along its length), and the
# suction spring holds a rod without spinning it about its axis.
BOWL = Task(id="test-bowl", setting="tabletop", objects=("red bowl", "blue block", "green block"),
            instruction="Put the red bowl left of the blue block.",
            acceptable=[{"object": "red bowl", "target": "left of blue block"}], category="test")
BANANA = Task(id="test-banana", setting="bimanual", objects=("banana", "mango"),
              instruction="Put the banana in the left bin.",
              acceptable=[{"object": "banana", "target": "left bin"}], category="test",
              meta={"positions": {"banana": [-0.15, 0.45], "mango": [0.3, 0.4]}})


@pytest.mark.parametrize("task, action", [
    (BOWL, Action(("red bowl",), "left of blue block")),
    (BANANA, Action(("banana",), "left bin", "left"))], ids=["bowl", "banana"])
def test_objects_that_need_their_own_grasp_reach_the_goal(task, action):
    state, _ = execute(task, (action,), 3)
    assert state.completed, state.finish
    assert judge.goal_reached(task, (action,), state, 3)
    assert not judge.state_satisfies(state, {"object": action.objects[0], "target": "right bin"
                                       if task is BANANA else "right of blue block"})


def test_a_can_grasped_from_the_side_is_put_down_upright(monkeypatch):
    # With no top-down grasp possible (a vertical closing axis cannot be tool-down), the
    # planner takes the tall can from the side; in physics it is carried and set down upright.
    import numpy as np
    from planners.motion.grasps import HandGrasps
    monkeypatch.setattr(HandGrasps, "finger_axis", lambda self, state, obj: np.array([0.0, 0.0, 1.0]))
    action = Action(("Coke can",), "front of table", "left")
    state, _ = execute(SCENARIO, (action,), 0)
    assert state.completed, state.finish
    assert judge.state_satisfies(state, {"object": "Coke can", "target": "front of table", "arm": "left"})
    assert not judge.state_satisfies(state, {"object": "Coke can", "target": "left bin"})


def test_a_cached_state_of_another_station_is_refused(tmp_path):
    """A valid cache line whose state is of another station than its task's is an error
    naming the file, the line and the field, never a state judged in the wrong station."""
    from calibration.errors import InputError

    job = ExecTask(SCENARIO, (TO_BIN,), 0)
    objects = {o: {"position": [0.4, 0.0, 0.05], "z_row": [0.0, 0.0, 1.0], "held_by": None}
               for o in SCENARIO.objects}
    row = {"key": job.key, "id": SCENARIO.id, "seed": 0, "actions": [TO_BIN.to_dict()],
           "state": {"station": "tabletop", "objects": objects, "finish": "all steps done"},
           "timings": {}, "code": {}}
    path = tmp_path / "c.jsonl"
    path.write_text(json.dumps(row) + "\n")
    with pytest.raises(InputError, match=r"c.jsonl:1, field 'state.station': the state of .* is of "
                                         r"station 'tabletop', not 'bimanual'"):
        ExecutionCache(path).state(job)
