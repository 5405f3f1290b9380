"""Every station builds with its ports and holds still for 1 s of simulated time."""
import numpy as np
import pytest

from planners.actions import Observation
from station.builder import build_station
from station.scenario import default_station_config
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

    diagram = idle_diagram(station)
    sim, _ = simulate(station, diagram, 0.0)
    ctx = sim.get_mutable_context()
    start = {n: station.object_pose(ctx, n).translation().copy() for n in station.object_bodies}
    sim.AdvanceTo(1.0)
    for n, p0 in start.items():
        p1 = station.object_pose(ctx, n).translation()
        assert np.linalg.norm(p1 - p0) < 1e-3, (n, p0, p1)  # no drift, no sinking
    plant_ctx = station.plant_context(ctx)
    for r in station.robots:
        q = station.plant.GetPositions(plant_ctx, station.plant.GetModelInstanceByName(r.name))
        assert np.abs(q - station.home(r.name)).max() < 2e-3  # holds home against gravity
    obs = d.GetOutputPort("observation").Eval(d.GetMyContextFromRoot(ctx))
    assert isinstance(obs, Observation)
    assert set(obs.object_names) == set(station.object_bodies)
    assert set(obs.places) == set(scenario.layout.place_names)
