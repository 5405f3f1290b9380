"""Frozen motion-planning problems: each plans as recorded, passes dense re-verification
and stays under its recorded cost bounds; unreachable requests are reported as such."""
import json
from pathlib import Path

import numpy as np
import pytest

from planners.actions import Action
from planners.motion.planner import planner_for
from planners.motion.state import MotionState
from planners.motion.verify import verify_plan
from station.layout import planning_scene

DATA = json.loads((Path(__file__).parent / "data" / "motion" / "trajopt_problems.json").read_text())
PROBLEMS = DATA["problems"]
_PLANNERS = {}


def _planner(station):
    if station not in _PLANNERS:
        _PLANNERS[station] = planner_for(station, planning_scene(station))
    return _PLANNERS[station]


def test_frozen_set_is_large_and_mixed():
    assert len(PROBLEMS) >= 20
    stations = {p["station"] for p in PROBLEMS}
    assert stations == {"bimanual", "tabletop", "kitchen"}
    assert any(p["expect"] == "unreachable" for p in PROBLEMS)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p["id"] for p in PROBLEMS])
def test_problem(problem):
    planner = _planner(problem["station"])
    state = MotionState({k: np.array(v) for k, v in problem.get("q", {}).items()},
                        {o["name"]: o["center"] for o in problem["objects"]},
                        {o["name"]: o["size"] for o in problem["objects"]})
    a = problem["action"]
    result = planner.plan(Action(tuple(a["objects"]), a["target"], a["arm"]), state)
    assert result.reason == problem["expect"], result.solver_stats.get("detail")
    if problem["expect"] != "ok":
        assert not result.success and result.trajectories == []
        return
    assert result.success and result.robot == problem["robot"]
    checks = verify_plan(planner.scene, result.trajectories, planner.scene.full_q(state.q))
    assert all(c.ok for c in checks), [c.reason for c in checks]
    assert result.duration <= problem["bounds"]["duration_s"]
    assert result.ee_path_length <= problem["bounds"]["ee_path_m"]
    # The gripper closes after the descent and stays closed until the place.
    names = [p.name for p in result.trajectories]
    assert names[:3] == ["approach", "descend", "lift"]
    assert [p.gripper for p in result.trajectories[:3]] == [False, False, True]
