"""RGB-D cameras over a station's work area (Drake RgbdSensor, VTK renderer, headless)."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import (ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera,
                              LightParameter, MakeRenderEngineVtk, RenderCameraCore,
                              RenderEngineVtkParams)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import CameraInfo, RgbdSensor, RgbdSensorDiscrete

from station.observation import CameraView
from station.perception import Intrinsics
from station.scenario import CameraConfig, Scenario

SKY_RGB = (0.8, 0.9, 1.0)
# VTK rasterizes with the principal point half a pixel before CameraInfo's centre
# (measured: a centred block spans pixels 310..328 of 640).
_VTK_PIXEL_SHIFT = 0.5


def camera_pose(cfg: CameraConfig) -> RigidTransform:
    """X_WC looking from ``position`` at ``target``; image "up" towards world +x."""
    p, t = np.array(cfg.position), np.array(cfg.target)
    z = (t - p) / np.linalg.norm(t - p)
    up = np.array([1.0, 0, 0]) if abs(z[0]) < 0.95 else np.array([0, 1.0, 0])
    y = -(up - up.dot(z) * z)
    y /= np.linalg.norm(y)
    return RigidTransform(RotationMatrix(np.column_stack([np.cross(y, z), y, z])), p)


def add_cameras(builder, scene_graph, scenario: Scenario) -> list[tuple]:
    """Add a VTK renderer and the scenario's cameras; export ``<cam>.rgb_image`` and
    ``<cam>.depth_image``. Returns (camera system, CameraView) pairs. Without ``fps`` a
    camera renders only when its image is read (a planner's observation is then current
    and an unobserved simulation pays nothing); with it, it samples periodically."""
    # Ceiling light straight down: top faces show their true colour from any camera angle.
    ceiling = LightParameter(type="directional", frame="world", direction=[0, 0, -1],
                             intensity=1.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(
        default_clear_color=list(SKY_RGB), lights=[ceiling])))
    views = []
    for cfg in scenario.camera_configs():
        info = CameraInfo(cfg.width, cfg.height, np.radians(cfg.fov_y_deg))
        core = RenderCameraCore("vtk", info, ClippingRange(0.05, 5.0), RigidTransform())
        X_WC = camera_pose(cfg)
        sensor = RgbdSensor(scene_graph.world_frame_id(), X_WC, ColorRenderCamera(core, False),
                            DepthRenderCamera(core, DepthRange(0.05, 5.0)))
        cam = builder.AddSystem(sensor if cfg.fps is None else
                                RgbdSensorDiscrete(sensor, 1.0 / cfg.fps, False))
        cam.set_name(cfg.name)
        builder.Connect(scene_graph.get_query_output_port(), cam.query_object_input_port())
        builder.ExportOutput(cam.color_image_output_port(), f"{cfg.name}.rgb_image")
        builder.ExportOutput(cam.depth_image_32F_output_port(), f"{cfg.name}.depth_image")
        views.append((cam, CameraView(cfg.name, Intrinsics(
            cfg.width, cfg.height, info.focal_x(), info.focal_y(),
            info.center_x() - _VTK_PIXEL_SHIFT, info.center_y() - _VTK_PIXEL_SHIFT),
            X_WC.GetAsMatrix4())))
    return views
