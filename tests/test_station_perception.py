"""Perception on rendered RGB-D images finds every object within 1 cm of the plant's pose."""
import random

import numpy as np
import pytest

from station.builder import build_station
from station.objects import objects_of
from station.perception import to_lab
from station.scenario import parse_station_config
from station.simulate import idle_diagram, simulate


@pytest.mark.parametrize("station_name, setting, seed", [
    ("tabletop", "tabletop", 11), ("tabletop", "food", 12), ("kitchen", "kitchen", 13),
    ("bimanual", "bimanual", 14)])
def test_perception_matches_the_plant_on_a_random_table(station_name, setting, seed):
    n = 3 if setting == "kitchen" else 5
    names = random.Random(seed).sample([o.name for o in objects_of(setting)], n)
    scenario = parse_station_config({"station": station_name, "observation": "perception",
                               "objects": [{"name": x} for x in names],
                               "random_placement": {"seed": seed}})
    station = build_station(scenario)
    diagram = idle_diagram(station)
    sim, _ = simulate(station, diagram, 0.001)  # the discrete cameras render at t = 0
    ctx = sim.get_context()
    inner = station.diagram.GetMyContextFromRoot(ctx)
    seen = station.diagram.GetOutputPort("observation").Eval(inner)
    truth = station.diagram.GetOutputPort("oracle.observation").Eval(inner)
    errors = station.perception_error(ctx)
    assert sorted(errors) == sorted(names) and max(errors.values()) < 0.01, errors
    assert sorted(seen.object_names) == sorted(truth.object_names)
    for obj in truth.objects:
        found = seen.find(obj.name)
        # The suction point lies on the object's top, well inside its outline.
        spec = next(o for o in objects_of(setting) if o.name == obj.name)
        assert abs(found.suction_point[2] - obj.suction_point[2]) < 0.01, obj.name
        assert np.linalg.norm(np.subtract(found.suction_point[:2], obj.position[:2])) \
            < 0.6 * spec.footprint_radius, obj.name
        if spec.shape in ("box", "rod"):  # the yaw of the long axis, modulo the shape's symmetry
            period = np.pi / 2 if spec.shape == "box" and spec.size[0] == spec.size[1] else np.pi
            error = (found.yaw - obj.yaw + period / 2) % period - period / 2
            assert abs(error) < 0.1, (obj.name, found.yaw, obj.yaw)


@pytest.mark.parametrize("station_name, setting", [
    ("tabletop", "tabletop"), ("tabletop", "food"), ("kitchen", "kitchen"),
    ("bimanual", "bimanual")])
def test_object_colours_are_separable(station_name, setting):
    """Colour segmentation needs each object apart from its peers and its station."""
    station = build_station(parse_station_config({"station": station_name, "cameras": []}))
    objs = objects_of(setting)
    lab = {o.name: to_lab(np.array([o.rgb]) * 255.0)[0] for o in objs}
    background = to_lab(np.array(station.background_rgb) * 255.0)
    for o in objs:
        assert np.linalg.norm(background - lab[o.name], axis=1).min() >= 20, o.name
        for p in objs:
            if p is not o:
                assert np.linalg.norm(lab[p.name] - lab[o.name]) >= 15, (o.name, p.name)


def test_perception_is_current_before_the_first_step():
    """A planner deciding at t = 0 must see the objects (cameras render when read)."""
    scenario = parse_station_config({"station": "tabletop", "observation": "perception",
                               "objects": [{"name": "red block"}, {"name": "green bowl"}]})
    station = build_station(scenario)
    ctx = idle_diagram(station).CreateDefaultContext()
    inner = station.diagram.GetMyContextFromRoot(ctx)
    seen = station.diagram.GetOutputPort("observation").Eval(inner)
    assert sorted(seen.object_names) == ["green bowl", "red block"]
