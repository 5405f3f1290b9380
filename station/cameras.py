"""The stations' RGB-D cameras (Drake ``CameraConfig`` entries of the scenario YAML, added
by ``ApplyCameraConfig`` as ``RgbdSensor`` systems): what perception needs to know about
them, and their images rendered only when read."""
from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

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


class CameraRenderer(LeafSystem):
    """The station's camera images, rendered on demand in a twin of the station.

    ``twin`` is a ``MakeHardwareStation`` Diagram of the same scenario with the cameras
    (and no drivers); the station itself has no render engine, because SceneGraph moves a
    render engine's copy of every geometry at each pose update, rendered or not (measured
    by benchmarks/sim_rtf.py: 1.4x the cost of a station without cameras). When an image
    port is evaluated, the twin's plant takes the station's positions (input ``state``)
    and its camera renders; outputs ``<cam>.rgb_image`` and ``<cam>.depth_image``.
    """

    def __init__(self, twin: Diagram, configs):
        super().__init__()
        self._twin = twin
        plant = twin.GetSubsystemByName("plant")
        self._context = twin.CreateDefaultContext()  # scratch: set from the input, then read
        self._plant, self._nq = plant, plant.num_positions()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        deps = {self.input_port_ticket(state.get_index())}
        for cfg in configs:
            for kind, image in (("rgb_image", ImageRgba8U), ("depth_image", ImageDepth32F)):
                source = twin.GetOutputPort(f"{cfg.name}.{kind}")
                self.DeclareAbstractOutputPort(
                    f"{cfg.name}.{kind}",
                    lambda image=image, cfg=cfg: AbstractValue.Make(image(cfg.width, cfg.height)),
                    lambda context, out, source=source: out.set_value(self._render(context, source)),
                    prerequisites_of_calc=deps)

    def _render(self, context, source):
        x = self.get_input_port().Eval(context)
        self._plant.SetPositions(self._plant_context, x[:self._nq])
        return source.Eval(self._context)
