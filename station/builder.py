"""Build a station Diagram from a scenario: plant, arms and their controllers, fixtures,
objects, suction, cameras and perception, Meshcat.

Exported ports are ``"{model_instance}.{port}"``: per arm ``<arm>.position`` (input,
joint positions to track) and ``<arm>.state_estimated``; per suction tool
``<tool>.command`` (input, 1 = on) and ``<tool>.grasped`` -- the tool is ``suction`` on a
one-arm station, ``suction_left``/``suction_right`` on the iiwa hands (``Station.grippers``
maps arm to tool); per camera ``<cam>.rgb_image`` and ``<cam>.depth_image``;
``query_object``, ``body_poses``, ``observation`` (oracle or perception, as the scenario
says), ``oracle.observation`` and, with cameras, ``perception.observation``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box as BoxShape
from pydrake.geometry import Cylinder, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction, MultibodyPlant,
                                     MultibodyPlantConfig)
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from planners.motion.geometry import RobotMount
from station import layout as layouts
from station.cameras import SKY_RGB, add_cameras
from station.objects import object_sdf
from station.observation import OracleObservation, PerceptionObservation
from station.scenario import Scenario, placements
from station.suction import Gripper, SuctionGrippers

_TOOL_FRAME = {"iiwa": "iiwa_grasp", "ur5": "suction_tip"}
_FRICTION = CoulombFriction(0.8, 0.6)
_FLOOR_Z = -0.75  # the work surfaces are at z = 0, table height above the floor
_PLATE_RGBA = {"blue plate": (0.15, 0.35, 0.85, 1.0), "green plate": (0.2, 0.7, 0.3, 1.0)}


@dataclass
class Station:
    """A built station: the Diagram and what planners need without reaching inside it."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    scenario: Scenario
    robots: tuple[RobotMount, ...]
    grippers: dict[str, str]  # robot name -> suction tool (port prefix)
    object_bodies: dict[str, object]  # object name -> RigidBody
    suction: SuctionGrippers
    background_rgb: list = field(default_factory=list)  # non-object colours seen by cameras
    meshcat: Meshcat | None = None
    visualizer: MeshcatVisualizer | None = None
    _keep: list = field(default_factory=list, repr=False)

    def plant_context(self, root_context):
        """The plant's (mutable) context inside ``root_context`` of this or an outer Diagram."""
        return self.plant.GetMyMutableContextFromRoot(root_context)

    def object_pose(self, root_context, name: str) -> RigidTransform:
        return self.plant.EvalBodyPoseInWorld(self.plant.GetMyContextFromRoot(root_context),
                                              self.object_bodies[name])

    def held_object(self, root_context, robot: str) -> str | None:
        """Name of the object sealed to ``robot``'s suction tool, or None."""
        k = list(self.grippers).index(robot)
        body = self.suction.held_object(self.suction.GetMyContextFromRoot(root_context), k)
        return None if body is None else next(n for n, b in self.object_bodies.items() if b == body)

    def perception_error(self, root_context) -> dict[str, float]:
        """Per object, the distance (m) between the perceived and the plant's position; inf
        for an object perception did not find."""
        ctx = self.diagram.GetMyContextFromRoot(root_context)
        seen = self.diagram.GetOutputPort("perception.observation").Eval(ctx)
        truth = self.diagram.GetOutputPort("oracle.observation").Eval(ctx)
        found = {o.name: np.array(o.position) for o in seen.objects}
        return {o.name: float(np.linalg.norm(found[o.name] - o.position)) if o.name in found
                else float("inf") for o in truth.objects}

    def home(self, robot: str) -> np.ndarray:
        return np.array(next(r.home for r in self.robots if r.name == robot))


def _gripper_names(robots) -> dict[str, str]:
    if len(robots) == 1:
        return {robots[0].name: "suction"}
    return {r.name: f"suction_{r.side}" for r in robots}


def _add_robot(parser: Parser, plant: MultibodyPlant, mount: RobotMount):
    (instance,) = parser.AddModels(mount.sdf)
    plant.RenameModelInstance(instance, mount.name)
    base = plant.get_body(plant.GetBodyIndices(instance)[0])
    plant.WeldFrames(plant.world_frame(), base.body_frame(),
                     RigidTransform(RollPitchYaw(0, 0, mount.base_yaw), list(mount.base_xyz)))
    return instance


def _add_fixtures(plant: MultibodyPlant, station: layouts.Station):
    """The layout's fixture boxes, the plates of the places named like one, and a floor
    (so a dropped object lands somewhere)."""
    world = plant.world_body()
    shapes = [(b.name, BoxShape(*b.size), RigidTransform(RollPitchYaw(0, 0, b.yaw), list(b.center)),
               b.rgba) for b in station.fixtures]
    shapes.append(("floor", BoxShape(4.0, 4.0, 0.02), RigidTransform([0, 0, _FLOOR_Z - 0.01]),
                   (0.3, 0.3, 0.3, 1.0)))
    for place in station.places:
        if place.name in _PLATE_RGBA:
            x, y, z = place.position
            shapes.append((place.name, Cylinder(0.09, z), RigidTransform([x, y, z / 2]),
                           _PLATE_RGBA[place.name]))
    for name, shape, X, rgba in shapes:
        plant.RegisterCollisionGeometry(world, X, shape, name, _FRICTION)
        plant.RegisterVisualGeometry(world, X, shape, name, np.array(rgba))


def _add_objects(parser: Parser, plant: MultibodyPlant, scenario: Scenario):
    bodies = {}
    for p in placements(scenario):
        (instance,) = parser.AddModelsFromString(object_sdf(p.spec, mass=p.mass), "sdf")
        body = plant.GetBodyByName("body", instance)
        plant.SetDefaultFloatingBaseBodyPose(body, RigidTransform(RollPitchYaw(0, 0, p.yaw),
                                                          list(p.position)))
        bodies[p.spec.name] = body
    return bodies


def _add_arm_control(builder, plant, instance, mount, scenario, keep: list):
    control = MultibodyPlant(scenario.plant.time_step)
    _add_robot(Parser(control), control, mount)
    control.Finalize()
    keep.append(control)
    n = control.num_positions()
    c = scenario.controller
    ctrl = builder.AddSystem(InverseDynamicsController(
        control, [c.kp] * n, [c.ki] * n, [c.kd] * n, False))
    ctrl.set_name(f"{mount.name}.controller")
    interp = builder.AddSystem(StateInterpolatorWithDiscreteDerivative(
        n, scenario.plant.time_step, suppress_initial_transient=True))
    interp.set_name(f"{mount.name}.desired_state")
    builder.Connect(plant.get_state_output_port(instance), ctrl.get_input_port_estimated_state())
    builder.Connect(interp.get_output_port(), ctrl.get_input_port_desired_state())
    builder.Connect(ctrl.get_output_port_control(), plant.get_actuation_input_port(instance))
    builder.ExportInput(interp.get_input_port(), f"{mount.name}.position")
    builder.ExportOutput(plant.get_state_output_port(instance), f"{mount.name}.state_estimated")
    plant.SetDefaultPositions(instance, list(mount.home))


def _background_colors(plant, scene_graph, object_bodies) -> list:
    """Diffuse colours of every rendered geometry that is not an object, plus the sky."""
    inspector = scene_graph.model_inspector()
    objects = {plant.GetBodyFrameIdOrThrow(b.index()) for b in object_bodies.values()}
    colors = {SKY_RGB}
    for gid in inspector.GetAllGeometryIds(Role.kPerception):
        if inspector.GetFrameId(gid) in objects:
            continue
        rgba = inspector.GetPerceptionProperties(gid).GetPropertyOrDefault("phong", "diffuse", None)
        if rgba is not None:
            colors.add((rgba.r(), rgba.g(), rgba.b()))
    return sorted(colors)


def _add_suction(builder, plant, scene_graph, scenario: Scenario, bodies: dict):
    """One suction tool per robot, wired to the plant; exports ``<tool>.command``/``.grasped``."""
    robots = scenario.layout.robots
    names = _gripper_names(robots)
    suction = builder.AddSystem(SuctionGrippers(
        plant, [Gripper(names[r.name], _TOOL_FRAME[r.kind], r.name) for r in robots],
        list(bodies.values()), rated_force=scenario.suction.rated_force,
        seal_distance=scenario.suction.seal_distance,
        leak_distance=scenario.suction.leak_distance, period=scenario.plant.time_step))
    suction.set_name("suction_grippers")
    builder.Connect(plant.get_body_poses_output_port(), suction.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    suction.GetInputPort("body_spatial_velocities"))
    builder.Connect(scene_graph.get_query_output_port(), suction.GetInputPort("query_object"))
    builder.Connect(suction.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())
    for g in names.values():
        builder.ExportInput(suction.GetInputPort(f"{g}.command"), f"{g}.command")
        builder.ExportOutput(suction.GetOutputPort(f"{g}.grasped"), f"{g}.grasped")
    return names, suction


def _add_observations(builder, plant, scene_graph, scenario: Scenario, bodies: dict) -> list:
    """Oracle and (with cameras) perception observations; exports ``observation`` (the one the
    scenario selects), ``oracle.observation`` and ``perception.observation``. Returns the
    background colours perception tells apart from the objects."""
    places = scenario.layout.place_names
    specs = [(p.spec, bodies[p.spec.name].index()) for p in placements(scenario)]
    oracle = builder.AddSystem(OracleObservation(specs, places))
    oracle.set_name("oracle")
    builder.Connect(plant.get_body_poses_output_port(), oracle.GetInputPort("body_poses"))
    builder.ExportOutput(oracle.GetOutputPort("observation"), "oracle.observation")
    chosen = oracle
    cameras = add_cameras(builder, scene_graph, scenario) if scenario.camera_configs() else []
    background = _background_colors(plant, scene_graph, bodies)
    if cameras:
        perception = builder.AddSystem(PerceptionObservation(
            [v for _, v in cameras], [s for s, _ in specs], background, places))
        perception.set_name("perception")
        for cam, view in cameras:
            builder.Connect(cam.color_image_output_port(),
                            perception.GetInputPort(f"{view.name}.rgb_image"))
            builder.Connect(cam.depth_image_32F_output_port(),
                            perception.GetInputPort(f"{view.name}.depth_image"))
        builder.ExportOutput(perception.GetOutputPort("observation"), "perception.observation")
        if scenario.observation == "perception":
            chosen = perception
    builder.ExportOutput(chosen.GetOutputPort("observation"), "observation")
    return background


def _frame_work_area(meshcat: Meshcat, area) -> None:
    """Point Meshcat's camera at the objects, from across the table and above (its default
    view from far away shows the station as a speck)."""
    target = np.array([(area.x[0] + area.x[1]) / 2, (area.y[0] + area.y[1]) / 2, 0.1])
    meshcat.SetCameraPose(target + [1.3, -0.5, 0.8], target)


def build_station(scenario: Scenario, *, meshcat: Meshcat | None = None) -> Station:
    """The station Diagram of ``scenario`` (see the module docstring for its ports)."""
    lay = scenario.layout
    builder = DiagramBuilder()
    cfg = scenario.plant
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=cfg.time_step, contact_model=cfg.contact_model,
        discrete_contact_approximation=cfg.discrete_contact_approximation), builder)
    parser = Parser(plant)
    instances = [_add_robot(parser, plant, r) for r in lay.robots]
    _add_fixtures(plant, lay)
    bodies = _add_objects(parser, plant, scenario)
    plant.Finalize()
    keep: list = []
    for instance, mount in zip(instances, lay.robots):
        _add_arm_control(builder, plant, instance, mount, scenario, keep)

    names, suction = _add_suction(builder, plant, scene_graph, scenario, bodies)
    background = _add_observations(builder, plant, scene_graph, scenario, bodies)
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")

    visualizer = None
    if meshcat is not None:
        _frame_work_area(meshcat, lay.object_area)
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(
            publish_period=scenario.visualization.publish_period))
    diagram = builder.Build()
    diagram.set_name(f"{scenario.station}_station")
    return Station(diagram, plant, scene_graph, scenario, lay.robots, names, bodies, suction,
                   background, meshcat, visualizer, keep)
