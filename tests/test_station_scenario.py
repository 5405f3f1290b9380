"""Station configs: defaults, YAML loading, random placement, and errors naming the field."""
import math

import pytest

from calibration.errors import InputError
from station.scenario import (default_station_config, drake_scenario, load_station_config, parse_station_config,
                              placements)


@pytest.mark.parametrize("station", ["bimanual", "tabletop", "kitchen"])
def test_default_scenarios_place_objects_in_the_area_without_overlap(station):
    scenario = default_station_config(station)
    area = scenario.layout.object_area
    done = placements(scenario)
    assert [p.spec.name for p in done] == [o.name for o in scenario.objects]
    for i, p in enumerate(done):
        assert area.x[0] <= p.position[0] <= area.x[1] and area.y[0] <= p.position[1] <= area.y[1]
        for q in done[i + 1:]:
            gap = math.dist(p.position[:2], q.position[:2])
            assert gap >= p.spec.footprint_radius + q.spec.footprint_radius


@pytest.mark.parametrize("station, names", [
    ("tabletop", ["red bowl", "green bowl", "yellow bowl", "blue bowl", "red block", "blue block"]),
    ("kitchen", ["Coke", "apple", "clean sponge", "rice chips"])])
def test_random_places_keep_off_the_fixtures(station, names):
    """No object is drawn over a plate's rim or against the cooktop (it would start pushed)."""
    for seed in range(60):
        config = parse_station_config({"station": station, "objects": [{"name": n} for n in names],
                                       "random_placement": {"seed": seed}})
        for p in placements(config):
            clear = config.layout.surface_clearance(p.position[:2], p.spec.footprint_radius, p.spec.height)
            assert clear >= config.random_placement.min_gap, (seed, p.spec.name, clear)


def test_seed_decides_the_random_placement():
    def at(seed):
        return [p.position for p in placements(parse_station_config(
            {"station": "tabletop", "objects": [{"name": "red block"}, {"name": "blue bowl"}],
             "random_placement": {"seed": seed}}))]
    assert at(1) == at(1) and at(1) != at(2)


def test_yaml_file_with_explicit_pose_and_mass(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("station: kitchen\nobjects:\n  - {name: Coke, position: [0.3, 0.0], mass: 2.0}\n"
                 "drake: {plant_config: {time_step: 0.002}}\n")
    config = load_station_config(f)
    (p,) = placements(config)
    assert p.position[:2] == (0.3, 0.0) and p.mass == 2.0
    assert abs(p.position[2] - p.spec.rest_z) < 1e-12
    assert drake_scenario(config).plant_config.time_step == 0.002


@pytest.mark.parametrize("data, field", [
    ({"station": "garage"}, "station"),
    ({"station": "tabletop", "objects": [{"name": "unicorn"}]}, "objects.0.name"),
    ({"station": "tabletop", "drake": {"plant_config": {"time_stepp": 1}}},
     "drake.plant_config.time_stepp"),
    ({"station": "tabletop", "drake": {"cameras": {"camera0": {"fpss": 1}}}},
     "drake.cameras.camera0.fpss"),
    ({"station": "tabletop", "drake": {"directives": [{"add_model": {
        "name": "x", "file": "package://knowno_drake/objects/nope.sdf"}}]}},
     "drake.directives.0.add_model.file"),
    ({"station": "tabletop", "suction": {"rated_force": 0}}, "suction.rated_force"),
    ({"station": "tabletop", "bogus": 1}, "bogus"),
    ({"station": "tabletop", "cameras": ["camera7"]}, "cameras.0"),
    ({"station": "tabletop", "objects": [{"name": "red block", "position": [0.4, 0]},
                                        {"name": "blue block", "position": [0.41, 0]}]},
     "objects.1.position"),
    ({"station": "tabletop", "objects": [{"name": "red bowl", "position": [0.5, 0.27]}]},
     "objects.0.position"),  # over the blue plate's rim
    ({"station": "tabletop", "objects": [{"name": "red block"}, {"name": "red block"}]},
     "objects.1.name"),
    ({"station": "kitchen", "objects": [{"name": "rice chips"}, {"name": "kettle chips"},
                                       {"name": "jalapeno chips"}, {"name": "multigrain chips"}]},
     "random_placement.area"),
])
def test_bad_config_names_the_field(data, field):
    with pytest.raises(InputError) as e:
        parse_station_config(data)
    assert e.value.field == field, str(e.value)


def test_bad_yaml_names_file_and_line(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("station: tabletop\nobjects: [\n")
    with pytest.raises(InputError) as e:
        load_station_config(f)
    assert e.value.path == str(f) and e.value.line is not None
    with pytest.raises(InputError):
        load_station_config(tmp_path / "missing.yaml")


@pytest.mark.parametrize("data", [
    {"station": "tabletop", "observation": "perception", "cameras": []},
    {"station": "tabletop", "cameras": ["camera0", "camera0"]}])
def test_camera_set_errors(data):
    with pytest.raises(InputError) as e:
        parse_station_config(data)
    assert "camera" in str(e.value)


def test_the_example_scenario_file_is_valid():
    from pathlib import Path
    scenario = load_station_config(Path(__file__).parents[1] / "examples" / "kitchen_scenario.yaml")
    assert scenario.station == "kitchen" and scenario.observation == "perception"
    assert len(placements(scenario)) == 3
    gains = drake_scenario(scenario).model_drivers["ur5"].gains  # the overlay merges
    assert gains["wrist_3_joint"].kp == 100 and gains["elbow_joint"].kp == 1600
