"""Plain geometric descriptions of a planning scene (no pydrake): robots, boxes, places."""
from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
WALL = 0.01  # m: the thickness of a bin's or drawer's walls and floor


@dataclass(frozen=True)
class RobotMount:
    """A robot model welded to the world: ``name`` is its model instance name.

    ``kind`` is ``"iiwa"`` (7 joints, frame ``iiwa_grasp``) or ``"ur5"`` (6 joints, frame
    ``suction_tip``); ``side`` is ``"left"``/``"right"`` for the bimanual arms, else None.
    """

    name: str
    kind: str
    sdf: str
    base_xyz: Vec3
    base_yaw: float = 0.0
    side: str | None = None
    home: tuple[float, ...] = ()


@dataclass(frozen=True)
class Box:
    """An axis-aligned (up to ``yaw`` about z) box obstacle: full ``size`` and ``center`` (m);
    ``round``: the upright cylinder inscribed in it (a can, a bowl) instead."""

    name: str
    size: Vec3
    center: Vec3
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = (0.6, 0.5, 0.4, 1.0)
    round: bool = False


@dataclass(frozen=True)
class Place:
    """A named target: ``position`` is where a placed object's bottom centre goes (m).

    ``release_height`` is how far above ``position`` the object's bottom is released
    (0 places it down; bins and drawers drop from above their rim). ``side`` restricts the
    place to one arm ("hand-over" left/right, "front of table" left/right), else None.
    ``hold`` places (hand-overs, pick-up) end with the object held, not released.
    ``container`` names the bin or drawer a drop lands in when it is not the place's own
    name ("bins": each arm's own bin).
    """

    name: str
    position: Vec3
    release_height: float = 0.0
    side: str | None = None
    hold: bool = False
    container: str | None = None


def open_box(name: str, *, center_xy: tuple[float, float], floor_z: float, outer: tuple[float, float],
             height: float, wall: float = WALL, rgba=(0.3, 0.5, 0.3, 1.0)) -> tuple[Box, ...]:
    """The five boxes (floor and four walls) of an open-top container (bin, drawer tray)."""
    cx, cy = center_xy
    lx, ly = outer
    zc = floor_z + height / 2
    return (
        Box(f"{name}/floor", (lx, ly, wall), (cx, cy, floor_z + wall / 2), rgba=rgba),
        Box(f"{name}/wall+x", (wall, ly, height), (cx + (lx - wall) / 2, cy, zc), rgba=rgba),
        Box(f"{name}/wall-x", (wall, ly, height), (cx - (lx - wall) / 2, cy, zc), rgba=rgba),
        Box(f"{name}/wall+y", (lx, wall, height), (cx, cy + (ly - wall) / 2, zc), rgba=rgba),
        Box(f"{name}/wall-y", (lx, wall, height), (cx, cy - (ly - wall) / 2, zc), rgba=rgba),
    )
