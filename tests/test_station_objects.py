"""The object table: the paper's sets, plausible specs, and SDF that Drake parses."""
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from calibration.errors import InputError
from station.objects import OBJECTS, get_object, object_sdf, objects_of


def test_the_papers_object_sets():
    assert len(objects_of("food")) == 28  # the hardware tabletop's toy food items
    assert len(objects_of("kitchen")) == 18
    assert {"Coke can", "Sprite can", "green apple", "banana", "mango", "red block",
            "pink plushie"} <= {o.name for o in objects_of("bimanual")}
    assert len({o.name for o in OBJECTS}) == len(OBJECTS)
    assert len({o.model_name for o in OBJECTS}) == len(OBJECTS)


def test_every_object_sdf_parses_with_its_mass_and_size():
    plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    parser = Parser(plant)
    for spec in OBJECTS:
        assert 0.005 <= spec.mass <= 1.0 and all(0.005 <= e <= 0.25 for e in spec.extent)
        (instance,) = parser.AddModelsFromString(object_sdf(spec), "sdf")
        body = plant.GetBodyByName("body", instance)
        assert plant.GetModelInstanceName(instance) == spec.model_name
        assert body.default_mass() == pytest.approx(spec.mass)
        assert len(plant.GetCollisionGeometriesForBody(body)) >= 1
    heavy = parser.AddModelsFromString(object_sdf(get_object("Coke"), mass=2.5).replace(
        'name="coke"', 'name="heavy_coke"'), "sdf")[0]
    assert plant.GetBodyByName("body", heavy).default_mass() == 2.5


def test_unknown_object_is_an_input_error():
    with pytest.raises(InputError, match="unknown object"):
        get_object("flux capacitor", field="objects.0.name")
