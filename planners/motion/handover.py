"""Arm to arm: when no arm alone reaches both an object and its target, :class:`HandOver`
plans one arm taking it by one end and carrying it to the hand-over point while the other
comes to meet it (one 14-DoF motion), the other taking it by the other end, the first
letting go and the second putting it at the target. Only for an object long enough for two
hands (HANDS_APART between the grasps, HANDOVER_END from each end)."""
from __future__ import annotations

import numpy as np
from pydrake.math import RotationMatrix

from planners.motion.grasps import GRASP_CLEARANCE, PREGRASP, Grasps, held_object
from planners.motion.ik import EETarget, seeds_toward, solve_ik
from planners.motion.pick_place import LIFT, pick_scenes, put, take
from planners.motion.results import Phase, PlanFailure, end_configuration
from planners.motion.scheduling import append, drive
from planners.motion.segments import HOLD_TOL
from planners.motion.state import MotionState
from planners.motion.steps import Step, StepSolver
from planners.motion.targets import placed, resolve_target, tool_goal

HANDS_APART = 0.12  # m between two hands' grasps on one object (their palms are 5 cm thick)
HANDOVER_END = 0.015  # m from an object's end to a hand-over grasp


class HandOver:
    """Hand-overs between the two robots of the scene at ``point`` (world xyz; None: none
    here), their steps planned by ``solver`` and grasps chosen by ``grasps``."""

    def __init__(self, solver: StepSolver, grasps: Grasps, point: tuple[float, float, float] | None):
        self.solver, self.grasps, self.point = solver, grasps, point
        self.scene = solver.scene

    def plan(self, target: str, state: MotionState, obj: str, q, stats):
        """(the two robots' names, the phases, the object's centre and yaw afterwards) of
        handing ``obj`` over on its way to ``target``, or None when no hand-over is
        possible (why is in ``stats["hand_over"]``)."""
        size = state.size(obj)
        reach = max(size[:2]) / 2 - HANDOVER_END
        if self.point is None or len(self.scene.robots) != 2 or obj in state.round or 2 * reach < HANDS_APART:
            stats["hand_over"] = f"{obj!r} cannot be handed from arm to arm here"
            return None
        yaw = state.yaw(obj) + (np.pi / 2 if size[1] > size[0] else 0.0)
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        grasp = self.grasps.point(state, obj)
        tried = []
        for giver, receiver in ((r.name, o.name) for r in self.scene.robots for o in self.scene.robots if r != o):
            ends = [e for e in (grasp + reach * axis, grasp - reach * axis)
                    if self.grasps.reachable(giver, q, [e, e + [0, 0, PREGRASP]])]
            try:
                place = resolve_target(self.scene, target, state, obj, self.scene.robot(receiver).side)
                goal = tool_goal(place, state, obj, grasp)  # the receiver holds it as high
                if not ends or not self.grasps.reachable(receiver, q, [goal]):
                    raise PlanFailure("unreachable", f"{giver} reaches neither end of {obj!r}" if not ends else
                                      f"{receiver} cannot reach {target!r}")
                phases, yaw = self._pass(giver, receiver, q, state, obj, ends[0], goal, place, stats)
            except PlanFailure as f:
                tried.append(f"{giver} to {receiver}: {f.reason} ({f})")
                continue
            return f"{giver} and {receiver}", phases, placed(place, state, obj), yaw
        stats["hand_over"] = "; ".join(tried)
        return None

    def _pass(self, giver, receiver, q0, state, obj, end, goal, place, stats) -> tuple[list[Phase], float]:
        """The phases of a hand-over and the object's yaw afterwards: ``giver`` takes
        ``obj`` at ``end``, ``receiver`` puts it at ``place`` (its tool at ``goal`` there)."""
        scene = self.scene
        approach, free = pick_scenes(scene, state, obj, q0)
        grasp = self.grasps.choose(giver, q0, end, None, free, state, obj)
        if grasp.side:
            raise PlanFailure("blocked", f"{obj!r} can be taken only from the side")
        phases: list[Phase] = []

        def stage(*steps):
            return append(self.solver, phases, steps, q0, stats)

        held, _ = drive(take(scene, giver, state, obj, grasp, approach, free), stage)
        q = end_configuration(scene, q0, phases)
        X_EO = held.held_by(giver).pose_in_tool()
        # At the hand-over the object lies along the line between the arms' bases, the giver's end toward it.
        toward = np.subtract(scene.robot(giver).base_xyz, scene.robot(receiver).base_xyz)
        X_WE = scene.ee_pose(giver, q)
        to_grasp = X_WE.rotation() @ -X_EO.translation()  # from the object's centre to the giver's tool
        turn = RotationMatrix.MakeZRotation(np.arctan2(toward[1], toward[0]) - np.arctan2(to_grasp[1], to_grasp[0]))
        d, point = turn @ to_grasp, np.asarray(self.point, dtype=float)
        give = EETarget(tuple(point + d), rotation=tuple((turn @ X_WE.rotation()).matrix().ravel()), angle_tol=HOLD_TOL)
        q_give = self.solver.goal("hand-over", held, giver, q, give, None)
        take_at = point + [-d[0], -d[1], d[2]]
        across = np.cross([0.0, 0.0, 1.0], d)
        across /= np.linalg.norm(across)
        q_take = next((q for q in (solve_ik(held, receiver, EETarget(tuple(take_at), finger_axis=tuple(a)),
                                            seeds_toward(scene, receiver, q_give, take_at), min_distance=GRASP_CLEARANCE)
                                   for a in (across, -across)) if q is not None), None)
        if q_take is None:
            raise PlanFailure("blocked", f"{receiver} cannot take {obj!r} at the hand-over")
        R_take = tuple(scene.ee_pose(receiver, q_take).rotation().matrix().ravel())
        stage(Step("move", "hand-over", held, giver, give, True, near=q_give),
              Step("move", "meet", held, receiver, EETarget(tuple(take_at + [0, 0, PREGRASP]), rotation=R_take,
                                                           angle_tol=HOLD_TOL), near=q_take))
        stage(Step("straight", "descend", held, receiver, take_at))
        q = stage(Step("settle", "take", held, receiver, gripper=True))
        X_EO_r = scene.ee_pose(receiver, q).inverse() @ scene.ee_pose(giver, q) @ X_EO
        taken = free.with_held(held_object(receiver, state, obj, X_EO_r, False))
        stage(Step("straight", "let go", taken, giver, scene.ee_pose(giver, q).translation() + [0, 0, LIFT]))
        yaw = drive(put(scene, receiver, taken, free, goal, place, False, None, X_EO_r.rotation()), stage)
        return phases, yaw
