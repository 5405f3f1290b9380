"""Build a station Diagram: ``MakeHardwareStation`` on the station's Drake scenario (plant,
fixtures, robots and their ``model_drivers``, cameras, Meshcat), with the suction tools and
the observations added in its ``prebuild_callback``.

Ports are ``"{model_instance}.{port}"``: per arm ``<arm>.position`` (input, joint
positions to track; turned into the driver's ``<arm>.desired_state``) and
``<arm>.state_estimated``; per suction tool ``<tool>.command`` (input, 1 = on) and
``<tool>.grasped`` -- the tool is ``suction`` on a one-arm station,
``suction_left``/``suction_right`` on the iiwa hands (``Station.grippers`` maps arm to
tool); per camera ``<cam>.rgb_image`` and ``<cam>.depth_image`` (rendered when read, in a
twin station: :class:`station.cameras.CameraRenderer`);
``query_object``, ``body_poses`` and the plant's other outputs; ``observation`` (oracle or
perception, as the config says), ``oracle.observation`` and, with cameras,
``perception.observation``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from manipulation.station import MakeHardwareStation
from pydrake.geometry import Meshcat, MeshcatVisualizer, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from calibration.errors import InputError
from planners.motion.geometry import RobotMount
from station import hardware
from station.cameras import SKY_RGB, CameraRenderer, camera_views
from station.objects import object_sdf
from station.observation import OracleObservation, PerceptionObservation
from station.package import PACKAGE_XML
from station.scenario import StationConfig, drake_scenario, placements
from station.suction import Gripper, SuctionGrippers

_TOOL_FRAME = {"iiwa": "iiwa_grasp", "ur5": "suction_tip"}
_FORCES = "suction_grippers.spatial_forces"


@dataclass
class Station:
    """A built station: the Diagram and what planners need without reaching inside it.
    ``config`` is the config it was built from, ``hardware`` the inner
    ``MakeHardwareStation`` Diagram of the Drake scenario ``hardware_scenario``."""

    diagram: Diagram
    hardware: Diagram
    hardware_scenario: object
    plant: MultibodyPlant
    scene_graph: object
    config: StationConfig
    robots: tuple[RobotMount, ...]
    grippers: dict[str, str]  # robot name -> suction tool (port prefix)
    object_bodies: dict[str, object]  # object name -> RigidBody
    suction: SuctionGrippers
    background_rgb: list  # non-object colours seen by cameras
    meshcat: Meshcat | None = None
    visualizer: MeshcatVisualizer | None = None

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


def _add_heavy_objects(config: StationConfig):
    """A parser_prefinalize_callback adding the objects whose mass the config overrides
    (a directive's SDF file carries the table's mass)."""
    def add(parser):
        plant = parser.plant()
        for p in placements(config):
            if p.mass != p.spec.mass:
                (instance,) = parser.AddModelsFromString(object_sdf(p.spec, mass=p.mass), "sdf")
                plant.SetDefaultFloatingBaseBodyPose(plant.GetBodyByName("body", instance),
                                                      RigidTransform(RollPitchYaw(0, 0, p.yaw), list(p.position)))
    return add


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


class _Extras:
    """The prebuild_callback: suction and observation systems beside the station's own."""

    def __init__(self, config: StationConfig, cameras: list, twin: Diagram | None):
        self.config, self.cameras, self.twin = config, cameras, twin

    def __call__(self, builder: DiagramBuilder) -> None:
        plant = builder.GetSubsystemByName("plant")
        scene_graph = builder.GetSubsystemByName("scene_graph")
        config, robots = self.config, self.config.layout.robots
        self.bodies = {p.spec.name: plant.GetBodyByName("body", plant.GetModelInstanceByName(
            p.spec.model_name)) for p in placements(config)}
        self.names = _gripper_names(robots)
        s = config.suction
        suction = builder.AddNamedSystem("suction_grippers", SuctionGrippers(
            plant, [Gripper(self.names[r.name], _TOOL_FRAME[r.kind], r.name) for r in robots],
            list(self.bodies.values()), rated_force=s.rated_force, seal_distance=s.seal_distance,
            leak_distance=s.leak_distance, period=plant.time_step()))
        builder.Connect(plant.get_body_poses_output_port(), suction.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        suction.GetInputPort("body_spatial_velocities"))
        builder.Connect(scene_graph.get_query_output_port(), suction.GetInputPort("query_object"))
        builder.ExportOutput(suction.GetOutputPort("spatial_forces"), _FORCES)
        for g in self.names.values():
            builder.ExportInput(suction.GetInputPort(f"{g}.command"), f"{g}.command")
            builder.ExportOutput(suction.GetOutputPort(f"{g}.grasped"), f"{g}.grasped")
        self.suction = suction
        self.background = _background_colors(plant, scene_graph, self.bodies)
        self._add_observations(builder, plant)

    def _add_observations(self, builder, plant) -> None:
        """Oracle and (with cameras) perception; perception reads the cameras' images only
        when its ``observation`` is evaluated (a decision), so motion renders nothing."""
        config = self.config
        places = config.layout.place_names
        specs = [(p.spec, self.bodies[p.spec.name].index()) for p in placements(config)]
        oracle = builder.AddNamedSystem("oracle", OracleObservation(specs, places))
        builder.Connect(plant.get_body_poses_output_port(), oracle.GetInputPort("body_poses"))
        builder.ExportOutput(oracle.GetOutputPort("observation"), "oracle.observation")
        chosen = oracle
        views = camera_views(self.cameras)
        if views:
            renderer = builder.AddNamedSystem("cameras", CameraRenderer(self.twin, self.cameras))
            builder.Connect(plant.get_state_output_port(), renderer.get_input_port())
            perception = builder.AddNamedSystem("perception", PerceptionObservation(
                views, [s for s, _ in specs], self.background, places))
            for view in views:
                for kind in ("rgb_image", "depth_image"):
                    port = renderer.GetOutputPort(f"{view.name}.{kind}")
                    builder.Connect(port, perception.GetInputPort(f"{view.name}.{kind}"))
                    builder.ExportOutput(port, f"{view.name}.{kind}")
            builder.ExportOutput(perception.GetOutputPort("observation"), "perception.observation")
            if config.observation == "perception":
                chosen = perception
        elif config.observation == "perception":
            raise InputError("observation 'perception' needs a camera; the station has none "
                             "left", path=config._path, field="observation")
        builder.ExportOutput(chosen.GetOutputPort("observation"), "observation")


def _frame_work_area(meshcat: Meshcat, area) -> None:
    """Point Meshcat's camera at the objects, from across the table and above (its default
    view from far away shows the station as a speck)."""
    target = np.array([(area.x[0] + area.x[1]) / 2, (area.y[0] + area.y[1]) / 2, 0.1])
    meshcat.SetCameraPose(target + [1.3, -0.5, 0.8], target)


def _make_hardware(scenario, meshcat, config: StationConfig, extras=None) -> Diagram:
    try:
        return MakeHardwareStation(scenario, meshcat, package_xmls=[PACKAGE_XML],
                                   parser_prefinalize_callback=_add_heavy_objects(config),
                                   prebuild_callback=extras)
    except RuntimeError as e:  # a directive naming a model or frame that is not there
        line = hardware.field_line(Path(config._path).read_text(), "drake.directives") \
            if config._path else None
        raise InputError(f"cannot build the station: {str(e).splitlines()[0]}",
                         path=config._path, line=line, field="drake.directives") from None


def build_station(scenario: StationConfig, *, meshcat: Meshcat | None = None) -> Station:
    """The station Diagram of ``scenario`` (see the module docstring for its ports): its
    ``MakeHardwareStation`` Diagram, and per arm the position-to-desired-state
    interpolator, with the suction forces fed back to the plant."""
    drake = drake_scenario(scenario)
    cameras = list(drake.cameras.values())
    # The cameras render in a twin without drivers (see CameraRenderer); the station has none.
    twin = _make_hardware(replace(drake, model_drivers={}), None, scenario) if cameras else None
    extras = _Extras(scenario, cameras, twin)
    if meshcat is not None:
        _frame_work_area(meshcat, scenario.layout.object_area)
    hardware = _make_hardware(replace(drake, cameras={}), meshcat, scenario, extras)
    builder = DiagramBuilder()
    hw = builder.AddNamedSystem("hardware_station", hardware)
    plant = hardware.GetSubsystemByName("plant")
    for r in scenario.layout.robots:
        n = plant.num_positions(plant.GetModelInstanceByName(r.name))
        interp = builder.AddNamedSystem(f"{r.name}.desired_state", StateInterpolatorWithDiscreteDerivative(
            n, plant.time_step(), suppress_initial_transient=True))
        builder.Connect(interp.get_output_port(), hw.GetInputPort(f"{r.name}.desired_state"))
        builder.ExportInput(interp.get_input_port(), f"{r.name}.position")
    builder.Connect(hw.GetOutputPort(_FORCES), hw.GetInputPort("applied_spatial_force"))
    for i in range(hw.num_input_ports()):
        port = hw.get_input_port(i)
        if not builder.IsConnectedOrExported(port):
            builder.ExportInput(port, port.get_name())
    for i in range(hw.num_output_ports()):
        if hw.get_output_port(i).get_name() != _FORCES:
            builder.ExportOutput(hw.get_output_port(i), hw.get_output_port(i).get_name())
    diagram = builder.Build()
    diagram.set_name(f"{scenario.station}_station")
    visualizer = next((s for s in hardware.GetSystems() if isinstance(s, MeshcatVisualizer)
                       and "illustration" in s.get_name()), None)
    return Station(diagram, hardware, drake, plant, hardware.GetSubsystemByName("scene_graph"), scenario,
                   scenario.layout.robots, extras.names, extras.bodies, extras.suction,
                   extras.background, meshcat, visualizer)
