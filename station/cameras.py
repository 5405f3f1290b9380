"""What perception needs to know about the stations' RGB-D cameras (Drake ``CameraConfig``
entries of the scenario YAML; ``ApplyCameraConfig`` adds them as ``RgbdSensor`` systems,
which render when their image ports are evaluated)."""
from __future__ import annotations

from pydrake.math import RigidTransform

from station.observation import CameraView
from station.perception import Intrinsics

SKY_RGB = (0.8, 0.9, 1.0)  # the cameras' background colour in the scenario YAMLs
# VTK rasterizes with the principal point half a pixel before CameraInfo's centre
# (measured: a centred block spans pixels 310..328 of 640).
_VTK_PIXEL_SHIFT = 0.5


def camera_views(configs) -> list[CameraView]:
    """A :class:`CameraView` (intrinsics, world pose of the colour camera) per config; the
    cameras are mounted in the world frame."""
    views = []
    for cfg in configs:
        color, _ = cfg.MakeCameras()
        info = color.core().intrinsics()
        X_WC = cfg.X_PB.GetDeterministicValue().multiply(cfg.X_BC.GetDeterministicValue())
        views.append(CameraView(cfg.name, Intrinsics(
            info.width(), info.height(), info.focal_x(), info.focal_y(),
            info.center_x() - _VTK_PIXEL_SHIFT, info.center_y() - _VTK_PIXEL_SHIFT),
            RigidTransform(X_WC).GetAsMatrix4()))
    return views
