"""The world as the motion planner sees it: :class:`MotionState`."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from calibration.errors import InputError
from planners.motion.geometry import Box


@dataclass(frozen=True)
class MotionState:
    """The world as the motion planner needs it: joint positions per robot, object centres
    (world xyz, or a RigidTransform whose yaw is the object's), full object sizes (x, y, z)
    in metres along the object's axes, where a suction cup seals on each object from
    above (world xyz; its top when not given) and which objects are round seen from above
    (cylinders, spheres, bowls: their footprint is a circle, not their box)."""

    q: dict[str, np.ndarray]
    object_poses: dict[str, object]
    object_sizes: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    suction_points: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    round: frozenset[str] = frozenset()

    def position(self, name: str) -> np.ndarray:
        if name not in self.object_poses:
            raise InputError(f"unknown object {name!r}; the state has {sorted(self.object_poses)}", field="objects")
        pose = self.object_poses[name]
        return np.asarray(pose.translation() if isinstance(pose, RigidTransform) else pose, dtype=float).reshape(3)

    def size(self, name: str) -> np.ndarray:
        if name not in self.object_sizes:
            raise InputError(f"no size for object {name!r} in the state", field="object_sizes")
        return np.asarray(self.object_sizes[name], dtype=float).reshape(3)

    def validate(self) -> None:
        """InputError for a non-finite pose or a size that is not three positive numbers."""
        for name in self.object_poses:
            if not np.all(np.isfinite(self.position(name))):
                raise InputError(f"object {name!r} has a non-finite pose", field="object_poses")
            size = self.size(name)
            if not np.all(np.isfinite(size)) or np.any(size <= 0):
                raise InputError(f"object {name!r} has size {size.tolist()}; expected three positive extents",
                                 field="object_sizes")

    def yaw(self, name: str) -> float:
        pose = self.object_poses[name]
        return float(RollPitchYaw(pose.rotation()).yaw_angle()) if isinstance(pose, RigidTransform) else 0.0

    def boxes(self, exclude: tuple[str, ...] = ()) -> tuple[Box, ...]:
        """Every object but ``exclude`` as an obstacle of its full extent at its pose (a
        cylinder if round, else a box)."""
        return tuple(Box(f"object {n}", tuple(self.size(n)), tuple(self.position(n)), self.yaw(n), round=n in self.round)
                     for n in sorted(self.object_poses) if n not in exclude)

    def suction_point(self, name: str) -> np.ndarray:
        if name in self.suction_points:
            return np.asarray(self.suction_points[name], dtype=float).reshape(3)
        return self.position(name) + [0.0, 0.0, self.size(name)[2] / 2]

    def moved(self, name: str, center, yaw: float) -> "MotionState":
        """The state with object ``name``'s centre at ``center`` and its yaw ``yaw`` (after a place)."""
        center = np.asarray(center, dtype=float)
        points = dict(self.suction_points)
        if name in points:
            points[name] = tuple(self.suction_point(name) - self.position(name) + center)
        return MotionState(self.q, {**self.object_poses, name: RigidTransform(RollPitchYaw(0, 0, yaw), center)},
                           self.object_sizes, points, self.round)

    def clearance(self, name: str, p, radius: float) -> float:
        """How far a circle of ``radius`` at xy ``p`` is from object ``name``'s footprint (its
        circle if round, else its box at its yaw); negative when they overlap."""
        c, half = self.position(name)[:2], self.size(name)[:2] / 2
        if name in self.round:
            return float(np.linalg.norm(np.asarray(p) - c) - half[0] - radius)
        yaw = self.yaw(name)
        rot = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
        return float(np.linalg.norm(np.maximum(np.abs(rot @ (np.asarray(p) - c)) - half, 0.0)) - radius)
