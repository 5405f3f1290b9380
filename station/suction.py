"""Suction grippers as a force-limited seal between a tool point and an object.

Model (why): a seal is a latch (discrete state) that closes only when the command is on and
the tool point is within ``seal_distance`` of an object's collision surface (a SceneGraph
signed-distance query; inside counts too, which is how the iiwa hands hold an object
between their fingers). While sealed, the cup holds the object at the relative pose it had
when the seal formed, by a stiff spatial spring-damper (plus the object's weight as
feed-forward) applied as an external force on the object, saturated at the cup's
``rated_force`` -- the pull a vacuum cup can exert. The tool bears the reaction of the spring
and the weight; the damper's, computed from the light wrist's velocity one step late, made
the UR5's wrist chatter at the time step (wrist_2 at +-3 rad/s carrying a 0.5 kg bottle), so
it acts on the object only. A too-heavy
object therefore stays down while the tool rises, slips past ``leak_distance`` and the
seal breaks, as on hardware; turning the command off releases it.

We chose this over toggling MultibodyPlant weld or distance constraints because those live
in the plant's context (active status, parameters), which no System in the Diagram can
change through ports -- only code holding the root context, such as a Simulator monitor --
and a weld's relative pose is fixed when the plant is built. An applied force is an
ordinary port, works with every discrete solver (constraints need SAP) and makes the force
limit physical rather than a rule. The spring is scaled by the object's mass and rotational
inertia matrix (natural frequency min(100, 0.2 / time_step) rad/s) so the explicit coupling stays stable
at the plant's time step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import LeafSystem

_ZETA = 1.0
_UP_G = np.array([0.0, 0.0, 9.81])


@dataclass(frozen=True)
class Gripper:
    """A suction tool: port prefix ``name``, the plant frame at the cup face (``tool``)."""

    name: str
    tool_frame: str
    model_instance: str


class SuctionGrippers(LeafSystem):
    """All suction tools of a station. Per gripper ``g``: input ``g.command`` (1 = on),
    output ``g.grasped`` (1 while sealed); plus plant-facing ports ``body_poses``,
    ``body_spatial_velocities``, ``query_object`` and output ``spatial_forces``."""

    def __init__(self, plant: MultibodyPlant, grippers: list[Gripper], object_bodies: list,
                 *, rated_force: float, seal_distance: float, leak_distance: float,
                 period: float):
        super().__init__()
        self._grippers = grippers
        self._frames = [plant.GetFrameByName(g.tool_frame, plant.GetModelInstanceByName(
            g.model_instance)) for g in grippers]
        self._objects = list(object_bodies)
        self._geometry_to_object = {gid: k for k, b in enumerate(self._objects)
                                    for gid in plant.GetCollisionGeometriesForBody(b)}
        self._mass = [b.default_mass() for b in self._objects]
        # Rotational inertia about the centre of mass, in the body frame: the spring is as stiff
        # about each axis as that axis' inertia asks (a scalar bound makes a rod spin about its axis).
        self._inertia = [b.default_rotational_inertia().CopyToFullMatrix3() for b in self._objects]
        self._omega = min(100.0, 0.2 / period)
        self._rated, self._seal, self._leak = rated_force, seal_distance, leak_distance
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self._commands = [self.DeclareVectorInputPort(f"{g.name}.command", 1) for g in grippers]
        # Per gripper: [object index or -1, p_TO (3), quaternion R_TO (4)].
        self._state = [self.DeclareDiscreteState(np.array([-1.0, 0, 0, 0, 1, 0, 0, 0]))
                       for _ in grippers]
        # The forces live in state, computed by the one per-step update: the plant reads them
        # without a Python call (they lag the poses by one step, within the spring's margin).
        none = AbstractValue.Make([ExternallyAppliedSpatialForce()])
        none.set_value([])
        self._forces = self.DeclareAbstractState(none)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        for k, g in enumerate(grippers):
            self.DeclareVectorOutputPort(
                f"{g.name}.grasped", 1,
                lambda ctx, out, k=k: out.SetAtIndex(0, float(self._held(ctx, k) >= 0)),
                {self.discrete_state_ticket(self._state[k])})
        self.DeclareStateOutputPort("spatial_forces", self._forces)

    def held_object(self, context, k: int):
        """The body held by gripper ``k`` (None when not sealed)."""
        i = self._held(context, k)
        return None if i < 0 else self._objects[i]

    def _held(self, context, k: int) -> int:
        return int(context.get_discrete_state(self._state[k]).value()[0])

    def _tool_pose(self, context, k: int) -> RigidTransform:
        poses = self._poses.Eval(context)
        frame = self._frames[k]
        return poses[int(frame.body().index())].multiply(frame.GetFixedPoseInBodyFrame())

    def _update(self, context, state):
        forces, poses = [], None
        for k in range(len(self._grippers)):
            x = state.get_mutable_discrete_state(self._state[k])
            if self._commands[k].Eval(context)[0] <= 0.5:
                x.SetAtIndex(0, -1.0)
                continue
            poses = poses or self._poses.Eval(context)
            held = self._held(context, k)
            X_WT = self._tool_pose(context, k)
            if held < 0:
                self._try_seal(context, k, X_WT, x, poses)
                continue
            X_WO = poses[int(self._objects[held].index())]
            p_des = X_WT.multiply(RigidTransform(
                Quaternion(x.value()[4:8]), x.value()[1:4])).translation()
            if np.linalg.norm(p_des - X_WO.translation()) > self._leak:
                x.SetAtIndex(0, -1.0)
            else:
                forces.extend(self._seal_forces(context, k, held, poses,
                                                self._velocities.Eval(context)))
        state.get_mutable_abstract_state(self._forces).set_value(forces)

    def _try_seal(self, context, k, X_WT, x, poses):
        query = self._query.Eval(context)
        hits = [(d.distance, self._geometry_to_object[d.id_G])
                for d in query.ComputeSignedDistanceToPoint(X_WT.translation(), self._seal)
                if d.id_G in self._geometry_to_object]
        if not hits:
            return
        obj = min(hits)[1]
        X_TO = X_WT.inverse().multiply(poses[int(self._objects[obj].index())])
        x.SetFromVector(np.concatenate([[obj], X_TO.translation(),
                                        X_TO.rotation().ToQuaternion().wxyz()]))

    def _seal_forces(self, context, k, i, poses, vels):
        x = context.get_discrete_state(self._state[k]).value()
        body_o, body_t = self._objects[i], self._frames[k].body()
        X_WT = self._tool_pose(context, k)
        X_WOd = X_WT.multiply(RigidTransform(Quaternion(x[4:8] / np.linalg.norm(x[4:8])), x[1:4]))
        X_WO, X_WB = poses[int(body_o.index())], poses[int(body_t.index())]
        V_WO, V_WB = vels[int(body_o.index())], vels[int(body_t.index())]
        p_WO, R_WO = X_WO.translation(), X_WO.rotation().matrix()
        # Velocity of the desired object origin, moving rigidly with the tool body.
        v_des = V_WB.translational() + np.cross(V_WB.rotational(), X_WOd.translation()
                                                 - X_WB.translation())
        w2, c = self._omega ** 2, 2 * _ZETA * self._omega
        # Gravity feed-forward: the cup pulls what holding the weight needs, then the spring.
        m, I_W = self._mass[i], R_WO @ self._inertia[i] @ R_WO.T
        f_k = m * (w2 * (X_WOd.translation() - p_WO) + _UP_G)
        f_c = m * c * (v_des - V_WO.translational())
        aa = AngleAxis((X_WOd.rotation().multiply(X_WO.rotation().inverse())).matrix())
        tau_k = I_W @ (w2 * aa.angle() * aa.axis())
        tau_c = I_W @ (c * (V_WB.rotational() - V_WO.rotational()))
        s_f = _scale(f_k + f_c, self._rated)
        s_tau = _scale(tau_k + tau_c, self._rated * 0.05)
        on_object = ExternallyAppliedSpatialForce()
        on_object.body_index = body_o.index()
        on_object.p_BoBq_B = np.zeros(3)
        on_object.F_Bq_W = SpatialForce(s_tau * (tau_k + tau_c), s_f * (f_k + f_c))
        # The tool bears the spring and the weight, not the damper (see the module docstring).
        on_tool = ExternallyAppliedSpatialForce()
        on_tool.body_index = body_t.index()
        on_tool.p_BoBq_B = X_WB.inverse().multiply(p_WO)
        on_tool.F_Bq_W = SpatialForce(-s_tau * tau_k, -s_f * f_k)
        return [on_object, on_tool]


def _scale(v: np.ndarray, limit: float) -> float:
    """The factor that brings ``v``'s norm within ``limit`` (1 when it is)."""
    n = np.linalg.norm(v)
    return 1.0 if n <= limit else limit / n
