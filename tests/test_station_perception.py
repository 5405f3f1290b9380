"""Perception on rendered RGB-D images finds every object within 1 cm of the plant's pose."""
import random

import numpy as np
import pytest

from station.builder import build_station
from station.cameras import SKY_RGB
from station.objects import get_object, objects_of
from station.perception import Intrinsics, locate, segment, to_lab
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


def _flat_scene(h=48, w=64):
    """A sky-coloured RGBA image, depth 1 m everywhere, and a camera at the world origin."""
    rgb = np.zeros((h, w, 4), np.uint8)
    rgb[..., :3] = (np.array(SKY_RGB) * 255).astype(np.uint8)
    return rgb, np.ones((h, w), np.float32), Intrinsics(w, h, 1000.0, 1000.0, w / 2, h / 2), np.eye(4)


def test_segment_keeps_components_in_the_corners_and_drops_specks():
    """Masks are exact where an object's pixels touch the image border and lie far apart."""
    block = get_object("red block")
    rgb, *_ = _flat_scene()
    colour = (np.array(block.rgb) * 255).astype(np.uint8)
    rgb[0:6, 58:64, :3] = colour  # 36 px in the top-right corner: the anchor
    rgb[40:48, 0:2, :3] = colour  # 16 px on the bottom-left border: another component
    rgb[20:22, 30:32, :3] = colour  # a 4 px speck: dropped
    (mask,) = segment(rgb, [block.rgb], [SKY_RGB])
    expected = np.zeros(mask.shape, np.uint8)
    expected[0:6, 58:64], expected[40:48, 0:2] = 2, 1
    assert np.array_equal(mask, expected)


def test_locate_grips_the_centre_of_a_flat_top_in_image_coordinates():
    """The suction point and centre come from the mask's own pixels wherever it lies."""
    block = get_object("red block")
    rgb, depth, K, X_WC = _flat_scene()
    mask = np.zeros(depth.shape, np.uint8)
    mask[10:21, 30:45] = 2  # 11 x 15 px, centre pixel (row 15, column 37)
    center, suction, _ = locate(mask, depth, K, X_WC, block)
    assert np.allclose(suction, [(37 - K.cx) / K.fx, (15 - K.cy) / K.fy, 1.0])
    assert np.allclose(center, [(37 - K.cx) / K.fx, (15 - K.cy) / K.fy, 1.0 - block.height / 2])
