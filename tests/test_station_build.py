"""Every station builds with its ports and holds still for 1 s of simulated time, crowded
tables included."""
import numpy as np
import pytest
from pydrake.systems.analysis import ExtractSimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from planners.actions import Observation
from station.builder import build_station
from station.scenario import default_station_config, parse_station_config, placements
from station.simulate import idle_diagram, simulate


@pytest.mark.parametrize("name", ["bimanual", "tabletop", "kitchen"])
def test_station_builds_and_rests(name):
    scenario = default_station_config(name).model_copy(update={"cameras": []})
    station = build_station(scenario)
    d = station.diagram
    for r in station.robots:
        assert d.HasInputPort(f"{r.name}.position") and d.HasOutputPort(f"{r.name}.state_estimated")
    for g in station.grippers.values():
        assert d.HasInputPort(f"{g}.command") and d.HasOutputPort(f"{g}.grasped")
    for port in ("query_object", "observation", "body_poses"):
        assert d.HasOutputPort(port)
    assert not d.HasOutputPort("camera0.rgb_image")

    ctx = _rests(station)
    plant_ctx = station.plant_context(ctx)
    for r in station.robots:
        q = station.plant.GetPositions(plant_ctx, station.plant.GetModelInstanceByName(r.name))
        assert np.abs(q - station.home(r.name)).max() < 2e-3  # holds home against gravity
    obs = d.GetOutputPort("observation").Eval(d.GetMyContextFromRoot(ctx))
    assert isinstance(obs, Observation)
    assert set(obs.object_names) == set(station.object_bodies)
    assert set(obs.places) == set(scenario.layout.place_names)


def _driven(overlay):
    """The tabletop station with its arm commanded 0.2 rad away from home, and suction off."""
    station = build_station(default_station_config("tabletop").model_copy(
        update={"cameras": [], "drake": overlay}))
    b = DiagramBuilder()
    inner = b.AddSystem(station.diagram)
    (robot,) = station.robots
    goal = b.AddSystem(ConstantVectorSource(np.array(robot.home) + 0.2))
    b.Connect(goal.get_output_port(), inner.GetInputPort(f"{robot.name}.position"))
    off = b.AddSystem(ConstantVectorSource(np.zeros(1)))
    b.Connect(off.get_output_port(), inner.GetInputPort("suction.command"))
    return station, b.Build()


def test_the_yamls_explicit_euler_integrates_the_drivers_exactly():
    """The simulator config of the YAML reaches the Simulator, and its explicit Euler gives
    RK3's motion: the only continuous states (PID integrals) have an integrand held
    constant between plant steps."""
    runs = []
    for overlay in (None, {"simulator_config": {"integration_scheme": "runge_kutta3"}}):
        station, diagram = _driven(overlay)
        sim, _ = simulate(station, diagram, 0.5)
        ctx = sim.get_context()
        runs.append((ExtractSimulatorConfig(sim).integration_scheme, ctx.get_continuous_state_vector().CopyToVector(),
                     station.plant.GetPositions(station.plant_context(sim.get_mutable_context()))))
    (euler, xc_e, q_e), (rk3, xc_r, q_r) = runs
    assert (euler, rk3) == ("explicit_euler", "runge_kutta3")
    assert np.abs(xc_e).max() > 1e-3  # the integrals did move
    assert np.allclose(xc_e, xc_r, rtol=0, atol=1e-12) and np.allclose(q_e, q_r, rtol=0, atol=1e-12)


def _rests(station, seconds: float = 1.0):
    """Idle ``station`` for ``seconds`` and check that no object left its placement by a
    millimetre (no drift, no sinking, nothing pushed); the root context afterwards."""
    sim, _ = simulate(station, idle_diagram(station), 0.0)
    ctx = sim.get_mutable_context()
    sim.AdvanceTo(seconds)
    for p in placements(station.config):
        now = station.object_pose(ctx, p.spec.name).translation()
        assert np.linalg.norm(now - p.position) < 1e-3, (p.spec.name, p.position, now)
    return ctx


def test_a_bowl_drawn_beside_a_plate_rests():
    """Random places keep off the plates: this seed once drew the red bowl 1.7 cm over the
    green plate's rim, and the plate pushed it 1.9 cm away before the arm moved."""
    names = ("red block", "red bowl", "yellow block", "yellow bowl", "green block", "green bowl")
    _rests(build_station(parse_station_config({"station": "tabletop", "objects": [{"name": n} for n in names],
                                               "cameras": [], "random_placement": {"seed": 1283389909}})), 0.5)
