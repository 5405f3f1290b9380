"""Perception on rendered RGB-D images finds every object within 1 cm of the plant's pose."""
import random

import numpy as np
import pytest

from station.builder import build_station
from station.objects import objects_of
from station.scenario import parse_scenario
from station.simulate import idle_diagram, simulate


@pytest.mark.parametrize("station_name, setting, seed", [
    ("tabletop", "tabletop", 11), ("tabletop", "food", 12), ("kitchen", "kitchen", 13),
    ("bimanual", "bimanual", 14)])
def test_perception_matches_the_plant_on_a_random_table(station_name, setting, seed):
    n = 3 if setting == "kitchen" else 5
    names = random.Random(seed).sample([o.name for o in objects_of(setting)], n)
    scenario = parse_scenario({"station": station_name, "observation": "perception",
                               "objects": [{"name": x} for x in names],
                               "random_placement": {"seed": seed}})
    station = build_station(scenario)
    diagram = idle_diagram(station)
    sim, _ = simulate(station, diagram, 0.001)  # the discrete cameras render at t = 0
    ctx = sim.get_context()
    inner = station.diagram.GetMyContextFromRoot(ctx)
    seen = station.diagram.GetOutputPort("observation").Eval(inner)
    truth = station.diagram.GetOutputPort("oracle.observation").Eval(inner)
    assert sorted(seen.object_names) == sorted(truth.object_names)
    for obj in truth.objects:
        found = seen.find(obj.name)
        assert np.linalg.norm(np.subtract(found.position, obj.position)) < 0.01, obj.name
        # The suction point lies on the object's top, well inside its outline.
        spec = next(o for o in objects_of(setting) if o.name == obj.name)
        assert abs(found.suction_point[2] - obj.suction_point[2]) < 0.01, obj.name
        assert np.linalg.norm(np.subtract(found.suction_point[:2], obj.position[:2])) \
            < 0.6 * spec.footprint_radius, obj.name
