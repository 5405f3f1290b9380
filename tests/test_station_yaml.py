"""The stations' Drake scenario YAMLs: each loads with LoadScenario and builds with
MakeHardwareStation as it is; the generated models are current; an overlay moves an object;
a bad YAML is an InputError naming the file and the field."""
from pathlib import Path

import numpy as np
import pytest
from manipulation.station import LoadScenario, MakeHardwareStation

from calibration.errors import InputError
from station.builder import build_station
from station.hardware import load_station_scenario, station_yaml
from station.layout import STATIONS
from station.package import PACKAGE_XML, generated_files
from station.scenario import load_station_config


@pytest.mark.parametrize("name", sorted(STATIONS))
def test_station_yaml_builds_with_make_hardware_station(name):
    scenario = LoadScenario(filename=str(station_yaml(name)))
    station = MakeHardwareStation(scenario, package_xmls=[PACKAGE_XML])
    plant = station.GetSubsystemByName("plant")
    ctx = plant.CreateDefaultContext()
    for mount in STATIONS[name].robots:  # the YAML's welds and home poses are the layout's
        assert station.HasInputPort(f"{mount.name}.desired_state")
        assert station.HasOutputPort(f"{mount.name}.state_estimated")
        robot = plant.GetModelInstanceByName(mount.name)
        base = plant.get_body(plant.GetBodyIndices(robot)[0])
        assert np.allclose(plant.EvalBodyPoseInWorld(ctx, base).translation(), mount.base_xyz)
        assert np.allclose(plant.GetPositions(ctx, robot), mount.home)
    for cam in scenario.cameras.values():
        assert station.HasOutputPort(f"{cam.name}.rgb_image")


def test_generated_models_are_current():
    """station/models holds what `python -m station.package` writes from the tables."""
    stale = [str(p) for p, text in generated_files().items()
             if not p.is_file() or p.read_text() != text]
    assert not stale, f"run `python -m station.package`; stale: {stale}"


def test_an_overlay_moves_one_object(tmp_path):
    base, top = tmp_path / "base.yaml", tmp_path / "top.yaml"
    base.write_text("station: tabletop\ncameras: []\nobjects:\n"
                    "  - {name: red block, position: [0.4, 0.1]}\n"
                    "  - {name: blue bowl, position: [0.5, -0.15]}\n")
    top.write_text("objects:\n  - {name: red block, position: [0.45, 0.2]}\n"
                   "drake: {plant_config: {time_step: 0.002}}\n")
    config = load_station_config(base, top)
    station = build_station(config)
    ctx = station.diagram.CreateDefaultContext()
    assert np.allclose(station.object_pose(ctx, "red block").translation()[:2], (0.45, 0.2))
    assert np.allclose(station.object_pose(ctx, "blue bowl").translation()[:2], (0.5, -0.15))
    assert station.plant.time_step() == 0.002


def _edited(tmp_path, old: str, new: str) -> Path:
    text = station_yaml("tabletop").read_text()
    assert old in text
    f = tmp_path / "tabletop.yaml"
    f.write_text(text.replace(old, new, 1))
    return f


@pytest.mark.parametrize("old, new, field, with_line", [
    ("package://knowno_drake/fixtures/tabletop/table.sdf",
     "package://knowno_drake/fixtures/tabletop/tabel.sdf", "directives.0.add_model.file", False),
    ("ur5: !InverseDynamicsDriver", "ur5: !InverseDynamicDriver", "model_drivers.ur5", True),
    ("ur5: !InverseDynamicsDriver", "ur6: !InverseDynamicsDriver", "model_drivers.ur6", False),
    ("  time_step: 0.004", "  time_stepp: 0.004", "plant_config.time_stepp", True),
])
def test_bad_station_yaml_names_file_and_field(tmp_path, old, new, field, with_line):
    f = _edited(tmp_path, old, new)
    with pytest.raises(InputError) as e:
        load_station_scenario(f)
    assert (e.value.path, e.value.field) == (str(f), field), str(e.value)
    line = next(k for k, text in enumerate(f.read_text().splitlines(), 1) if new in text)
    assert e.value.line == (line if with_line else None) and "\n" not in str(e.value)


def test_readme_shows_the_tabletop_yaml_as_shipped():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert station_yaml("tabletop").read_text() in readme
