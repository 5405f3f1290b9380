"""A collision-only Drake model of a station for IK, trajectory optimization and checks.

Built from :mod:`planners.motion.geometry` descriptions (robots, obstacle boxes, places), so
the motion planners never import ``station``. A held object is a box (or cylinder) registered on the
end-effector body (same-body pairs are never checked), shrunk by ``HELD_SHRINK`` so an
object resting on a surface at grasp or place time does not count as a collision.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.systems.framework import DiagramBuilder

from planners.motion.geometry import Box, Place, RobotMount

EE_FRAME = {"iiwa": "iiwa_grasp", "ur5": "suction_tip"}
BASE_LINK = {"iiwa": "iiwa_link_0", "ur5": "base_link"}
HELD_SHRINK = 0.01  # m removed from a held object's height (resting on a surface is not collision)
HELD_GEOMETRY = "held_object"  # the name of a held object's collision geometry, then its robot's


@dataclass(frozen=True)
class HeldObject:
    """An object of full ``size`` held by ``robot`` (``round``: a cylinder). Held from above,
    its centre sits ``offset`` m along the EE z axis (and ``shift`` along its x and y: held
    off-centre) and its x axis at ``yaw`` about that axis from the EE x axis; held from the
    ``side``, its centre sits ``offset`` along the EE x axis (which points down) and ``yaw``
    turns it about its own vertical axis. Its geometry is ``margin`` larger on every side, or
    without one ``HELD_SHRINK`` lower (resting where it is taken or put is no collision)."""

    robot: str
    size: tuple[float, float, float]
    offset: float = 0.0
    yaw: float = 0.0
    round: bool = False
    side: bool = False
    shift: tuple[float, float] = (0.0, 0.0)
    margin: float = 0.0  # m the geometry grows by on every side (carried: it hangs and swings); 0: shrunk

    def pose_in_tool(self) -> RigidTransform:
        if self.side:
            return RigidTransform(RotationMatrix.MakeYRotation(-np.pi / 2) @ RotationMatrix.MakeZRotation(self.yaw),
                                  [self.offset, 0.0, 0.0])
        return RigidTransform(RotationMatrix.MakeZRotation(self.yaw), [*self.shift, self.offset])


def _shape(size, round_: bool):
    """A box of full ``size``, or the upright cylinder inscribed in it."""
    return DrakeCylinder(min(size[0], size[1]) / 2, size[2]) if round_ else DrakeBox(*size)


class PlanningScene:
    """Robots welded at their bases, obstacle boxes on the world, and the objects the robots
    hold (at most one each).

    Positions are handled as one vector over all robots (plant order); :meth:`slice` gives a
    robot's block and :meth:`full_q` assembles it from a per-robot dict.
    """

    def __init__(self, robots: tuple[RobotMount, ...], obstacles: tuple[Box, ...],
                 places: tuple[Place, ...] = (), held: tuple[HeldObject, ...] = ()):
        self.robots = tuple(robots)
        self.obstacles = tuple(obstacles)
        self.places = tuple(places)
        self.held = tuple(held)
        self._held_cache: dict[tuple[HeldObject, ...], PlanningScene] = {}
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = Parser(self.plant)
        parser.SetAutoRenaming(True)
        self._instances = {}
        for r in self.robots:
            (inst,) = parser.AddModels(r.sdf)
            self.plant.RenameModelInstance(inst, r.name)
            X = RigidTransform(RollPitchYaw(0, 0, r.base_yaw), list(r.base_xyz))
            self.plant.WeldFrames(self.plant.world_frame(), self.plant.GetFrameByName(BASE_LINK[r.kind], inst), X)
            self._instances[r.name] = inst
        world = self.plant.world_body()
        for b in self.obstacles:
            X = RigidTransform(RollPitchYaw(0, 0, b.yaw), list(b.center))
            self.plant.RegisterCollisionGeometry(world, X, _shape(b.size, b.round), b.name, CoulombFriction(0.5, 0.5))
        for h in self.held:
            size = ([v + 2 * h.margin for v in h.size] if h.margin else
                    [*h.size[:2], max(h.size[2] - HELD_SHRINK, 0.005)])
            body = self.ee_frame(h.robot).body()
            X = self.ee_frame(h.robot).GetFixedPoseInBodyFrame() @ h.pose_in_tool()
            self.plant.RegisterCollisionGeometry(body, X, _shape(size, h.round), f"{HELD_GEOMETRY} {h.robot}",
                                                 CoulombFriction(0.5, 0.5))
        self.plant.Finalize()
        self._filter_near_links()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._sg_context = self.scene_graph.GetMyContextFromRoot(self.context)

    def _filter_near_links(self) -> None:
        """Exclude self-collision between links at most two joints apart (wrist, shoulder)."""
        plant, cfm = self.plant, self.scene_graph.collision_filter_manager()
        for inst in self._instances.values():
            parent = {}
            for j in plant.GetJointIndices(inst):
                joint = plant.get_joint(j)
                parent[joint.child_body().index()] = (joint.parent_body().index(), joint.num_positions() > 0)

            def hops_up(b):
                out, hops = [], 0
                while b in parent and hops < 2:
                    b, moving = parent[b]
                    if b == plant.world_body().index():
                        break
                    hops += moving
                    out.append(b)
                return out

            for child in parent:
                for anc in hops_up(child):
                    ga = plant.GetCollisionGeometriesForBody(plant.get_body(child))
                    gb = plant.GetCollisionGeometriesForBody(plant.get_body(anc))
                    if ga and gb:
                        cfm.Apply(CollisionFilterDeclaration().ExcludeBetween(GeometrySet(ga), GeometrySet(gb)))

    # ---- robots and positions -------------------------------------------------------
    def robot(self, name: str) -> RobotMount:
        for r in self.robots:
            if r.name == name:
                return r
        raise ValueError(f"no robot {name!r} in the scene (have {[r.name for r in self.robots]})")

    def instance(self, name: str):
        self.robot(name)
        return self._instances[name]

    def slice(self, name: str) -> slice:
        """The block of robot ``name``'s joints in the full position vector."""
        joints = self.plant.GetJointIndices(self.instance(name))
        starts = [self.plant.get_joint(j).position_start() for j in joints if self.plant.get_joint(j).num_positions()]
        return slice(min(starts), max(starts) + 1)

    def ee_frame(self, name: str):
        return self.plant.GetFrameByName(EE_FRAME[self.robot(name).kind], self.instance(name))

    @cached_property
    def lower(self) -> np.ndarray:
        return self.plant.GetPositionLowerLimits()

    @cached_property
    def upper(self) -> np.ndarray:
        return self.plant.GetPositionUpperLimits()

    @cached_property
    def velocity_limit(self) -> np.ndarray:
        return self.plant.GetVelocityUpperLimits()

    @cached_property
    def acceleration_limit(self) -> np.ndarray:
        return self.plant.GetAccelerationUpperLimits()

    def full_q(self, q: dict[str, np.ndarray]) -> np.ndarray:
        """Assemble the full position vector; robots missing from ``q`` are at their home."""
        unknown = set(q) - {r.name for r in self.robots}
        if unknown:
            raise ValueError(f"joint positions given for unknown robot(s) {sorted(unknown)}; "
                             f"scene has {[r.name for r in self.robots]}")
        out = np.zeros(self.plant.num_positions())
        for r in self.robots:
            sl = self.slice(r.name)
            v = np.asarray(q.get(r.name, r.home or np.zeros(sl.stop - sl.start)), dtype=float).reshape(-1)
            if v.size != sl.stop - sl.start:
                raise ValueError(f"robot {r.name!r} has {sl.stop - sl.start} joints, got a joint vector of size {v.size}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"robot {r.name!r} joint vector has non-finite entries: {v}")
            out[sl] = v
        return out

    # ---- queries --------------------------------------------------------------------
    def set_q(self, q_full: np.ndarray) -> None:
        self.plant.SetPositions(self.plant_context, q_full)

    def ee_pose(self, name: str, q_full: np.ndarray) -> RigidTransform:
        self.set_q(q_full)
        return self.ee_frame(name).CalcPoseInWorld(self.plant_context)

    def _query(self):
        return self.plant.get_geometry_query_input_port().Eval(self.plant_context)

    def in_collision(self, q_full: np.ndarray) -> bool:
        self.set_q(q_full)
        return self._query().HasCollisions()

    def min_distance(self, q_full: np.ndarray, max_distance: float = 0.1) -> float:
        """Smallest signed distance among checked pairs (``max_distance`` when all are farther)."""
        self.set_q(q_full)
        pairs = self._query().ComputeSignedDistancePairwiseClosestPoints(max_distance)
        return min((p.distance for p in pairs), default=max_distance)

    def colliding_pairs(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        self.set_q(q_full)
        qo = self._query()
        insp = qo.inspector()
        return [(insp.GetName(p.id_A), insp.GetName(p.id_B)) for p in qo.ComputePointPairPenetration()]

    def held_by(self, robot: str) -> HeldObject | None:
        return next((h for h in self.held if h.robot == robot), None)

    def with_held(self, *held: HeldObject | None) -> "PlanningScene":
        """This scene with each of ``held`` attached, in place of what its robot held before
        (None: nothing added; scenes are cached per set of held objects)."""
        held = tuple(h for h in held if h is not None)
        if not held:
            return self
        robots = {r.name for r in self.robots}
        for h in held:
            if h.robot not in robots:
                raise ValueError(f"held object on unknown robot {h.robot!r}")
        key = tuple(h for h in self.held if h.robot not in {n.robot for n in held}) + held
        if key not in self._held_cache:
            self._held_cache[key] = PlanningScene(self.robots, self.obstacles, self.places, key)
        return self._held_cache[key]

    def without(self, names) -> "PlanningScene":
        """This scene (same held objects) without the obstacles named in ``names``."""
        kept = tuple(b for b in self.obstacles if b.name not in set(names))
        return self if len(kept) == len(self.obstacles) else PlanningScene(self.robots, kept, self.places, self.held)

    def with_obstacles(self, extra: tuple[Box, ...]) -> "PlanningScene":
        """This scene (same held objects) with the boxes ``extra`` added as obstacles."""
        if not extra:
            return self
        return PlanningScene(self.robots, self.obstacles + tuple(extra), self.places, self.held)
