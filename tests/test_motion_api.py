"""The motion planner's interface: trajectory format, reachability, and clear errors."""
import numpy as np
import pytest

from calibration.errors import InputError
from planners.actions import Action
from planners.motion.planner import planner_for
from planners.motion.state import MotionState
from planners.motion.targets import SPOT_GAP, resolve_target
from station.layout import STATIONS, planning_scene, station


@pytest.fixture(scope="module")
def bimanual():
    return planner_for("bimanual", planning_scene("bimanual"))


STATE = MotionState({}, {"apple": (0.5, 0.3, 0.04)}, {"apple": (0.08, 0.08, 0.08)})


def test_phases_are_continuous_and_grasp_at_the_object(bimanual):
    result = bimanual.plan(Action(("apple",), "left bin"), STATE)
    assert result.success, result.solver_stats
    q = bimanual.scene.full_q({})
    sl = bimanual.scene.slice("iiwa_left")
    for prev, nxt in zip(result.trajectories, result.trajectories[1:]):
        assert nxt.trajectory.start_time() == 0.0
        assert np.allclose(prev.trajectory.value(prev.trajectory.end_time()), nxt.trajectory.value(0.0), atol=1e-6)
    descend = result.trajectories[1].trajectory
    q[sl] = descend.value(descend.end_time()).ravel()
    grasp = bimanual.scene.ee_pose("iiwa_left", q)
    assert np.allclose(grasp.translation()[:2], [0.5, 0.3], atol=0.003)
    assert grasp.rotation().matrix()[2, 2] < -0.99  # tool axis down
    assert result.trajectories[0].trajectory.rows() == 7


def test_reachability_limits_each_arm(bimanual):
    q = bimanual.scene.full_q({})
    assert bimanual.grasps.reachable("iiwa_left", q, [(0.5, 0.4, 0.05)])
    assert not bimanual.grasps.reachable("iiwa_left", q, [(0.5, -0.6, 0.05)])
    assert not bimanual.grasps.reachable("iiwa_right", q, [(0.3, 0.88, 0.3)])  # the other arm's bin


def test_bad_requests_raise(bimanual):
    with pytest.raises(InputError, match="unknown object 'pear'"):
        bimanual.plan(Action(("pear",), "left bin"), STATE)
    with pytest.raises(InputError, match="unknown target 'sink'"):
        bimanual.plan(Action(("apple",), "sink"), STATE)
    bad = MotionState({"iiwa_left": np.zeros(6)}, STATE.object_poses, STATE.object_sizes)
    with pytest.raises(ValueError, match="has 7 joints, got a joint vector of size 6"):
        bimanual.plan(Action(("apple",), "left bin"), bad)
    with pytest.raises(ValueError, match="unknown station"):
        station("garage")


def test_layouts_name_every_place_and_start_collision_free():
    names = {p.name for s in STATIONS.values() for p in s.places}
    assert names >= {"left bin", "right bin", "hand-over", "front of table", "blue plate", "green plate",
                     "top drawer", "bottom drawer", "recycling bin", "compost bin", "landfill bin",
                     "microwave", "cooktop", "pick-up"}
    for name in STATIONS:
        scene = planning_scene(name)
        assert not scene.in_collision(scene.full_q({})), name


def test_a_second_object_sent_to_the_same_relation_goes_to_a_free_spot():
    planner = planner_for("tabletop", planning_scene("tabletop"))
    sizes = {"red bowl": (0.14, 0.14, 0.05), "red block": (0.04, 0.04, 0.04), "green block": (0.04, 0.04, 0.04)}
    state = MotionState({}, {"red bowl": (0.45, 0.0, 0.025), "red block": (0.35, -0.2, 0.02)}, sizes)
    first = resolve_target(planner.scene, "left of red bowl", state, "red block", None)
    state = MotionState({}, {**state.object_poses, "red block": (*first.position[:2], 0.02),
                             "green block": (0.35, 0.2, 0.02)}, sizes)
    second = resolve_target(planner.scene, "left of red bowl", state, "green block", None)
    gap = np.hypot(*np.subtract(second.position[:2], first.position[:2]))
    assert gap >= 2 * np.hypot(0.02, 0.02) + SPOT_GAP  # footprints apart, not stacked
    d = np.subtract(second.position[:2], (0.45, 0.0))
    assert 0.04 < d[1] < 0.3 and abs(d[0]) < 0.1  # still left of the bowl


def test_non_finite_pose_is_input_error(bimanual):
    bad = MotionState({}, {"apple": (0.5, float("nan"), 0.04)}, STATE.object_sizes)
    with pytest.raises(InputError, match="non-finite pose"):
        bimanual.plan(Action(("apple",), "left bin"), bad)


def test_an_object_on_the_grasp_point_of_another_blocks_it(bimanual):
    # A plushie sits right over the block: no collision-free pre-grasp pose exists.
    sizes = {"red block": (0.04, 0.04, 0.04), "pink plushie": (0.1, 0.1, 0.1)}
    state = MotionState({}, {"red block": (0.5, 0.3, 0.02), "pink plushie": (0.5, 0.3, 0.17)}, sizes)
    result = bimanual.plan(Action(("red block",), "left bin", "left"), state)
    assert not result.success and result.reason == "blocked", result.solver_stats


def test_toppra_failing_on_every_grid_falls_back_to_a_slower_uniform_timing(bimanual, monkeypatch):
    from planners.motion import timing
    from planners.motion.verify import verify
    from pydrake.trajectories import PiecewisePolynomial
    scene, sl = bimanual.scene, bimanual.scene.slice("iiwa_left")
    q0 = scene.full_q({})
    q1 = q0.copy()
    q1[sl] += 0.6
    path = PiecewisePolynomial.CubicShapePreserving([0.0, 0.1], np.column_stack([q0, q1]), True)
    monkeypatch.setattr(timing, "_solutions", lambda *a: iter([None, None, None]))
    timed = timing.retime(scene, path)
    assert np.allclose(timed.value(timed.end_time()).ravel(), q1, atol=1e-6)
    assert verify(scene, "iiwa_left", timed).ok  # within the joint velocity limits (0.1 s is far too fast)
    a = np.column_stack([timed.EvalDerivative(t, 2).ravel() for t in np.linspace(0, timed.end_time(), 200)])
    assert np.all(np.abs(a) <= scene.acceleration_limit[:, None] * 1.05)


def test_no_free_spot_for_a_relation_is_blocked():
    planner = planner_for("tabletop", planning_scene("tabletop"))
    sizes = {n: (0.14, 0.14, 0.05) for n in ("red bowl", "blue bowl", "green bowl")} | {"red block": (0.04, 0.04, 0.04)}
    # Bowls fill the whole region left of the block (4-30 cm along +y, within 10 cm across).
    state = MotionState({}, {"red block": (0.45, -0.2, 0.02), "blue bowl": (0.45, -0.07, 0.025),
                             "green bowl": (0.45, 0.08, 0.025), "red bowl": (0.3, 0.3, 0.025)}, sizes,
                        round=frozenset(["red bowl", "blue bowl", "green bowl"]))
    result = planner.plan(Action(("red bowl",), "left of red block"), state)
    assert not result.success and result.reason == "blocked", result.solver_stats
    free = MotionState({}, {n: p for n, p in state.object_poses.items() if n == "red block" or n == "red bowl"},
                       sizes, round=state.round)
    spot = resolve_target(planner.scene, "left of red block", free, "red bowl", None)
    assert free.clearance("red block", spot.position[:2], 0.07) >= SPOT_GAP


def test_a_relation_spot_stays_on_the_counter():
    """"Next to the orange" near the counter's front edge, the apple beside it: the first
    free spot along the relation hung the bottle 1.3 cm over the edge (it fell to the
    floor); the spot chosen keeps its footprint SPOT_GAP inside the counter."""
    from pydrake.math import RigidTransform, RollPitchYaw
    from knowno_drake.executive import object_sizes
    from station.objects import get_object
    objects = {"bottled tea": (0.41, -0.036, 1.27), "apple": (0.266, 0.086, 0.294), "orange": (0.262, -0.068, -1.038),
               "rice chips": (0.345, -0.241, -2.543), "plastic bowl": (0.412, 0.099, 1.676)}
    state = MotionState({}, {n: RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, get_object(n).rest_z])
                             for n, (x, y, yaw) in objects.items()}, object_sizes(objects),
                        round=frozenset(["bottled tea", "apple", "orange", "plastic bowl"]))
    planner = planner_for("kitchen", planning_scene("kitchen"))
    spot = resolve_target(planner.scene, "next to orange", state, "bottled tea", None)
    counter = next(b for b in planner.scene.obstacles if b.name == "counter")
    inner = np.asarray(counter.size[:2]) / 2 - 0.033 - SPOT_GAP
    assert np.all(np.abs(np.subtract(spot.position[:2], counter.center[:2])) <= inner + 1e-9), spot.position


def test_an_elongated_object_is_grasped_across_its_narrow_side(bimanual):
    from pydrake.math import RigidTransform, RollPitchYaw
    yaw = 0.7
    state = MotionState({}, {"banana": RigidTransform(RollPitchYaw(0, 0, yaw), [0.5, 0.3, 0.018])},
                        {"banana": (0.18, 0.036, 0.036)})
    result = bimanual.plan(Action(("banana",), "left bin"), state)
    assert result.success, result.solver_stats
    descend = next(p for p in result.trajectories if p.name == "descend").trajectory
    q = bimanual.scene.full_q({"iiwa_left": descend.value(descend.end_time()).ravel()})
    fingers = bimanual.scene.ee_pose("iiwa_left", q).rotation().matrix()[:, 1]
    assert abs(fingers @ [np.cos(yaw), np.sin(yaw), 0.0]) < 0.05  # closing across the banana's axis


def test_a_second_object_put_on_an_object_goes_on_top_of_the_first():
    planner = planner_for("tabletop", planning_scene("tabletop"))
    sizes = {n: (0.04, 0.04, 0.04) for n in ("red block", "blue block", "green block")}
    state = MotionState({}, {"green block": (0.5, 0.0, 0.02), "red block": (0.4, 0.2, 0.02),
                             "blue block": (0.4, -0.2, 0.02)}, sizes)
    result = planner.plan(Action(("red block", "blue block"), "green block"), state)
    assert result.success, result.solver_stats
    on_first = MotionState({}, {**state.object_poses, "red block": (0.5, 0.0, 0.06)}, sizes)
    assert resolve_target(planner.scene, "green block", on_first, "blue block", None).position[2] == pytest.approx(0.08)


def test_round_objects_are_cylinders_in_the_planning_scene():
    from pydrake.geometry import Box as DrakeBox
    from pydrake.geometry import Cylinder, Role
    planner = planner_for("tabletop", planning_scene("tabletop"))
    state = MotionState({}, {"red bowl": (0.5, 0.0, 0.025), "red block": (0.4, 0.2, 0.02)},
                        {"red bowl": (0.14, 0.14, 0.05), "red block": (0.04, 0.04, 0.04)}, round=frozenset(["red bowl"]))
    scene = planner.scene.with_obstacles(state.boxes())
    inspector = scene.scene_graph.model_inspector()
    shapes = {inspector.GetName(g): inspector.GetShape(g)
              for g in inspector.GetAllGeometryIds(Role.kProximity) if inspector.GetName(g).startswith("object")}
    assert isinstance(shapes["object red bowl"], Cylinder) and shapes["object red bowl"].radius() == 0.07
    assert isinstance(shapes["object red block"], DrakeBox)


def test_a_tall_object_under_a_board_is_grasped_from_the_side(bimanual):
    from planners.motion.verify import verify_plan
    # A board 3 cm over the Coke can leaves no room for the hand above it; the can is tall
    # and fits between the fingers, so the planner takes it from the side.
    sizes = {"Coke can": (0.066, 0.066, 0.12), "board": (0.14, 0.14, 0.02)}
    state = MotionState({}, {"Coke can": (0.5, 0.3, 0.06), "board": (0.5, 0.3, 0.16)}, sizes,
                        round=frozenset(["Coke can"]))
    result = bimanual.plan(Action(("Coke can",), "left bin", "left"), state)
    assert result.success, result.solver_stats
    descend = next(p for p in result.trajectories if p.name == "descend").trajectory
    q = bimanual.scene.full_q({"iiwa_left": descend.value(descend.end_time()).ravel()})
    R = bimanual.scene.ee_pose("iiwa_left", q).rotation().matrix()
    assert R[2, 0] < -0.99 and abs(R[2, 2]) < 0.05  # the tool horizontal, its x axis down
    scene = bimanual.scene.with_obstacles(state.boxes(exclude=("Coke can",)))
    assert all(v.ok for v in verify_plan(scene, result.trajectories, bimanual.scene.full_q({})))
    low = MotionState({}, state.object_poses, {**sizes, "Coke can": (0.066, 0.066, 0.05)}, round=state.round)
    assert not bimanual.plan(Action(("Coke can",), "left bin", "left"), low).success  # not tall: top-down only


def test_two_objects_dropped_in_one_bin_land_side_by_side_inside_it(bimanual):
    state = MotionState({}, {"red block": (0.5, 0.3, 0.02), "green block": (0.45, 0.2, 0.02)},
                        {"red block": (0.04, 0.04, 0.04), "green block": (0.04, 0.04, 0.04)})
    result = bimanual.plan(Action(("red block", "green block"), "left bin", "left"), state)
    assert result.success, result.solver_stats
    scene = bimanual.scene
    drops = [scene.ee_pose(p.robot, scene.full_q({p.robot: p.trajectory.value(p.trajectory.end_time()).ravel()}))
             .translation()[:2] for p in result.trajectories if p.name == "transfer"]
    floor = next(b for b in scene.obstacles if b.name == "left bin/floor")
    inner = np.asarray(floor.size[:2]) / 2 - 0.01 - 0.02  # the walls, half a block
    assert all(np.all(np.abs(d - floor.center[:2]) < inner) for d in drops)
    assert np.linalg.norm(drops[0] - drops[1]) > 0.04 * np.sqrt(2) + SPOT_GAP  # not on top of each other
