"""Systems that output the planner's :class:`planners.actions.Observation`.

:class:`OracleObservation` reads object poses from the plant; :class:`PerceptionObservation`
segments the camera images (station.perception). Both output port ``observation``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from planners.actions import Observation, ObservedObject
from station.perception import Intrinsics, detect


@dataclass(frozen=True)
class CameraView:
    """What perception needs to know about one camera: name, intrinsics, pose X_WC (4x4)."""

    name: str
    intrinsics: Intrinsics
    X_WC: np.ndarray


class OracleObservation(LeafSystem):
    """Object positions (body origins), suction points (above the origin, at
    ``ObjectSpec.suction_z``) and yaws from ``body_poses``."""

    def __init__(self, objects: list[tuple], places: tuple[str, ...]):
        """``objects``: (ObjectSpec, BodyIndex) pairs."""
        super().__init__()
        self._objects, self._places = objects, places
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("observation", lambda: AbstractValue.Make(Observation(())),
                                       self._calc)

    def _calc(self, context, output):
        poses = self._poses.Eval(context)
        seen = []
        for spec, index in self._objects:
            X = poses[int(index)]
            p = X.translation()
            top = p + np.array([0.0, 0.0, spec.suction_z])
            yaw = float(RollPitchYaw(X.rotation()).yaw_angle())
            seen.append(ObservedObject(spec.name, tuple(map(float, p)), tuple(map(float, top)), yaw))
        output.set_value(Observation(tuple(seen), self._places))


class PerceptionObservation(LeafSystem):
    """Objects detected in the cameras' images; per camera ``c`` inputs ``c.rgb_image`` and
    ``c.depth_image``. An object seen by several cameras keeps its largest mask."""

    def __init__(self, cameras: list[CameraView], objects: list, background_rgb: list,
                 places: tuple[str, ...]):
        super().__init__()
        self._cameras, self._objects = cameras, objects
        self._background, self._places = background_rgb, places
        self._inputs = [(self.DeclareAbstractInputPort(f"{c.name}.rgb_image",
                                                       AbstractValue.Make(ImageRgba8U())),
                         self.DeclareAbstractInputPort(f"{c.name}.depth_image",
                                                       AbstractValue.Make(ImageDepth32F())))
                        for c in cameras]
        self.DeclareAbstractOutputPort("observation", lambda: AbstractValue.Make(Observation(())),
                                       self._calc)

    def _calc(self, context, output):
        best: dict[str, tuple[ObservedObject, int]] = {}
        for cam, (rgb_port, depth_port) in zip(self._cameras, self._inputs):
            rgb = np.asarray(rgb_port.Eval(context).data)
            depth = np.asarray(depth_port.Eval(context).data)[..., 0]
            for obs, pixels in detect(rgb, depth, cam.intrinsics, cam.X_WC, self._objects,
                                      self._background):
                if obs.name not in best or pixels > best[obs.name][1]:
                    best[obs.name] = (obs, pixels)
        order = [o.name for o in self._objects]
        seen = sorted((o for o, _ in best.values()), key=lambda o: order.index(o.name))
        output.set_value(Observation(tuple(seen), self._places))
