"""Geometry of the three stations: robots, fixtures, named places (world frame, metres).

Every station's table/counter top is the plane z = 0; x points away from the robots, y to
the robots' left. The bimanual arms stand at y = +-0.4 facing the table: each reaches
its own bin and the near half of the table, the middle strip is reachable by both, and
neither reaches the far end of the table nor the other arm's bin (paper appendix A2:
limited reach makes the arm choice the ambiguity). Place names are the target strings of
:class:`planners.actions.Action`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from planners.motion.geometry import Box, Place, RobotMount, open_box

MODELS = Path(__file__).resolve().parent / "models"
IIWA7_SDF = str(MODELS / "robots" / "iiwa7.sdf")
UR5_SDF = str(MODELS / "robots" / "ur5_suction.sdf")

# Joint acceleration limits (rad/s^2), also in the SDFs as drake:acceleration.
IIWA7_ACCELERATION_LIMITS = (8.57,) * 7
UR5_ACCELERATION_LIMITS = (8.0,) * 6

# Plates are thin cylinders at the places named like one.
PLATE_RGBA = {"blue plate": (0.15, 0.35, 0.85, 1.0), "green plate": (0.2, 0.7, 0.3, 1.0)}
PLATE_RADIUS = 0.09  # m

_SURFACE_TOL = 0.001  # m: a fixture whose top is this close to z = 0 is part of the surface

IIWA_HOME = (0.0, 0.35, 0.0, -1.6, 0.0, 1.2, 0.0)
UR5_HOME = (0.0, -1.9, 1.9, -1.571, -1.571, 0.0)


@dataclass(frozen=True)
class Area:
    """An axis-aligned rectangle on the table (x and y bounds) where objects may be placed."""

    x: tuple[float, float]
    y: tuple[float, float]


@dataclass(frozen=True)
class Layout:
    """One station's geometry: its robots, fixture boxes, named places and object area (the
    fixture models of the package are generated from it, see :mod:`station.package`)."""

    name: str
    robots: tuple[RobotMount, ...]
    fixtures: tuple[Box, ...]
    places: tuple[Place, ...]
    object_area: Area

    def place(self, name: str, side: str | None = None) -> Place:
        """The place called ``name`` (for one-sided places, the one on ``side``)."""
        found = [p for p in self.places if p.name == name and (p.side is None or side is None or p.side == side)]
        if not found:
            known = sorted({p.name for p in self.places})
            raise KeyError(f"station {self.name!r} has no place {name!r} (side {side!r}); places: {known}")
        return found[0]

    @property
    def place_names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p.name for p in self.places))

    def surface_clearance(self, xy, radius: float, height: float) -> float:
        """How far a footprint circle (``radius`` at ``xy``, ``height`` tall, standing on the
        work surface z = 0) keeps from every fixture that stands up from that surface within
        its height: a plate, a cooktop, a bin's wall (m; negative: they overlap)."""
        gaps = [math.dist(xy, p.position[:2]) - PLATE_RADIUS for p in self.places if p.name in PLATE_RGBA]
        for b in self.fixtures:
            if b.center[2] + b.size[2] / 2 > _SURFACE_TOL and b.center[2] - b.size[2] / 2 < height:
                c, s = math.cos(b.yaw), math.sin(b.yaw)
                dx, dy = xy[0] - b.center[0], xy[1] - b.center[1]
                out = [abs(c * dx + s * dy) - b.size[0] / 2, abs(-s * dx + c * dy) - b.size[1] / 2]
                gaps.append(math.hypot(*(max(v, 0.0) for v in out)) if max(out) > 0 else max(out))
        return min(gaps, default=math.inf) - radius


def _table(center_x: float, size_xy: tuple[float, float], name: str = "table") -> Box:
    return Box(name, (size_xy[0], size_xy[1], 0.05), (center_x, 0.0, -0.025), rgba=(0.55, 0.4, 0.25, 1.0))


def _bimanual() -> Layout:
    robots = (
        RobotMount("iiwa_left", "iiwa", IIWA7_SDF, (0.0, 0.4, 0.0), side="left", home=IIWA_HOME),
        RobotMount("iiwa_right", "iiwa", IIWA7_SDF, (0.0, -0.4, 0.0), side="right", home=IIWA_HOME),
    )
    bins = open_box("left bin", center_xy=(0.3, 0.88), floor_z=0.0, outer=(0.3, 0.3), height=0.15) + \
        open_box("right bin", center_xy=(0.3, -0.88), floor_z=0.0, outer=(0.3, 0.3), height=0.15)
    places = (
        Place("left bin", (0.3, 0.88, 0.01), release_height=0.2, side="left"),
        Place("right bin", (0.3, -0.88, 0.01), release_height=0.2, side="right"),
        Place("bins", (0.3, 0.88, 0.01), release_height=0.2, side="left", container="left bin"),
        Place("bins", (0.3, -0.88, 0.01), release_height=0.2, side="right", container="right bin"),
        Place("hand-over", (0.45, 0.62, 0.25), side="left", hold=True),
        Place("hand-over", (0.45, -0.62, 0.25), side="right", hold=True),
        Place("front of table", (0.65, 0.15, 0.0), side="left"),
        Place("front of table", (0.65, -0.15, 0.0), side="right"),
        Place("pick-up", (0.4, 0.3, 0.3), side="left", hold=True),
        Place("pick-up", (0.4, -0.3, 0.3), side="right", hold=True),
    )
    return Layout("bimanual", robots, (_table(0.45, (0.6, 1.4)),) + bins, places, Area((0.3, 0.62), (-0.6, 0.6)))


def _tabletop() -> Layout:
    robots = (RobotMount("ur5", "ur5", UR5_SDF, (0.0, 0.0, 0.0), home=UR5_HOME),)
    places = (
        Place("blue plate", (0.5, 0.4, 0.01)),
        Place("green plate", (0.5, -0.4, 0.01)),
        Place("pick-up", (0.35, 0.0, 0.3), hold=True),
    )
    return Layout("tabletop", robots, (_table(0.5, (0.8, 1.2)),), places, Area((0.3, 0.62), (-0.28, 0.28)))


KITCHEN_BINS = {"landfill bin": 0.0, "recycling bin": 0.22, "compost bin": 0.44}


def _kitchen() -> Layout:
    robots = (RobotMount("ur5", "ur5", UR5_SDF, (0.0, 0.0, 0.0), home=UR5_HOME),)
    counter = Box("counter", (0.6, 0.6, 0.04), (0.45, 0.0, -0.02), rgba=(0.8, 0.8, 0.75, 1.0))
    cabinet = Box("drawer cabinet", (0.3, 0.34, 0.5), (0.69, 0.47, -0.25), rgba=(0.7, 0.6, 0.5, 1.0))
    top_drawer = open_box("top drawer", center_xy=(0.44, 0.47), floor_z=-0.13, outer=(0.2, 0.3), height=0.1,
                          rgba=(0.75, 0.65, 0.55, 1.0))
    bottom_drawer = open_box("bottom drawer", center_xy=(0.17, 0.47), floor_z=-0.4, outer=(0.26, 0.3),
                             height=0.12, rgba=(0.75, 0.65, 0.55, 1.0))
    bins = sum((open_box(n, center_xy=(x, -0.47), floor_z=-0.3, outer=(0.2, 0.2), height=0.28,
                         rgba=rgba) for (n, x), rgba in zip(KITCHEN_BINS.items(),
                                                            ((0.3, 0.3, 0.3, 1), (0.2, 0.4, 0.8, 1), (0.3, 0.6, 0.2, 1)))),
               ())
    microwave = (
        Box("microwave/body", (0.25, 0.36, 0.22), (0.65, 0.18, 0.11), rgba=(0.85, 0.85, 0.85, 1.0)),
    )
    cooktop = Box("cooktop", (0.24, 0.3, 0.02), (0.6, -0.15, 0.01), rgba=(0.1, 0.1, 0.1, 1.0))
    places = (
        Place("top drawer", (0.44, 0.47, -0.12), release_height=0.12),
        # Released 0.22 m over its floor: at 0.15 a flat chips bag put the tool 0.2 m under the
        # counter, where the UR5 has no collision-free IK (tests/test_execute.py).
        Place("bottom drawer", (0.15, 0.47, -0.39), release_height=0.22),
        Place("recycling bin", (0.22, -0.47, -0.29), release_height=0.35),
        Place("compost bin", (0.44, -0.47, -0.29), release_height=0.35),
        Place("landfill bin", (0.0, -0.47, -0.29), release_height=0.35),
        # The microwave is a closed box to a top-down suction tool; its place is the tray in
        # front of the open door (the object is put in by the door, outside this model).
        Place("microwave", (0.4, 0.15, 0.0)),
        Place("cooktop", (0.6, -0.15, 0.02)),
        Place("pick-up", (0.3, 0.0, 0.3), hold=True),
    )
    fixtures = (counter, cabinet) + top_drawer + bottom_drawer + bins + microwave + (cooktop,)
    return Layout("kitchen", robots, fixtures, places, Area((0.25, 0.42), (-0.25, 0.1)))


STATIONS: dict[str, Layout] = {s.name: s for s in (_bimanual(), _tabletop(), _kitchen())}


def station(name: str) -> Layout:
    """The layout of station ``name`` (``bimanual``, ``tabletop`` or ``kitchen``)."""
    try:
        return STATIONS[name]
    except KeyError:
        raise ValueError(f"unknown station {name!r}; expected one of {sorted(STATIONS)}") from None


def obstacle_boxes(name: str) -> tuple[Box, ...]:
    """The fixture boxes of station ``name`` that motion planning must avoid."""
    return station(name).fixtures


def planning_scene(name: str):
    """A collision-only :class:`planners.motion.scene.PlanningScene` of station ``name``."""
    from planners.motion.scene import PlanningScene

    s = station(name)
    return PlanningScene(robots=s.robots, obstacles=s.fixtures, places=s.places)
