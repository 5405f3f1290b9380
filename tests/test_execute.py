"""Physics of given actions in the real station, judged from the final state; the execution
cache runs each distinct (scenario, actions, seed) once and resumes."""
from __future__ import annotations

import json

import pytest

from planners.actions import Action
from conftest import judge
from knowno_drake.execute import ExecTask, ExecutionCache, execute, run_actions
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


# Kitchen counters from benchmarks/dense_tables.py where the UR5 failed (kitchen-3-12 and a
# chips bag for the bottom drawer), each with the objects where that table had them.
def _kitchen(objects: dict):
    """The kitchen's station config with ``objects`` (name -> ((x, y), yaw)) placed so."""
    from station.scenario import parse_station_config
    return parse_station_config({"station": "kitchen", "cameras": [], "objects": [
        {"name": n, "position": list(xy), "yaw": yaw} for n, (xy, yaw) in objects.items()]})


def test_a_tall_bottle_lifted_beside_an_orange_leaves_it_where_it_was():
    # With soft joint gains (kp 200) the wrist lagged 6 deg under the bottle's weight, the
    # lift drifted 1.5 cm sideways and the bottle's foot rolled the orange off the counter.
    config = _kitchen({"Coke": ((0.282, -0.151), -2.83), "bottled tea": ((0.363, -0.060), -0.838),
                       "orange": ((0.270, -0.006), -0.265), "dirty sponge": ((0.398, 0.077), -2.065),
                       "Pepsi": ((0.396, -0.174), -2.478)})
    action = Action(("bottled tea",), "pick-up")
    state = run_actions(config, [action]).final_state()
    assert state.completed, state.finish
    assert judge.state_satisfies(state, {"object": "bottled tea", "target": "pick-up"})
    assert judge.displaced(config, (action,), state) == []


def test_a_flat_chips_bag_goes_into_the_bottom_drawer():
    # Released 0.15 m over the drawer's floor, a 4 cm bag put the tool 0.2 m below the
    # counter, where the UR5 found no collision-free IK.
    config = _kitchen({"kettle chips": ((0.3, -0.1), 0.3), "apple": ((0.3, 0.08), 0.0)})
    action = Action(("kettle chips",), "bottom drawer")
    state = run_actions(config, [action]).final_state()
    assert state.completed, state.finish
    assert judge.state_satisfies(state, {"object": "kettle chips", "target": "bottom drawer"})
    assert not judge.state_satisfies(state, {"object": "kettle chips", "target": "top drawer"})
    assert judge.displaced(config, (action,), state) == []
