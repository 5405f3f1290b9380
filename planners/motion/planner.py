"""The planner interface: ``plan(action, state) -> PlanResult`` for the bimanual iiwas and the
UR5 with suction. A plan is a list of phases (approach, descend, lift, transfer, place,
retreat), each a joint trajectory of one robot plus the gripper flag during that phase.

Per object the planner picks a robot that reaches it and its target and drives that pick's
steps (:mod:`planners.motion.pick_place`) one after another; a two-object action with no arm
named runs both arms at once (:mod:`planners.motion.scheduling`), and an object no arm alone
can carry is handed from arm to arm (:mod:`planners.motion.handover`). Every object of the
state is an obstacle at its pose; the object being moved is left out only from the descent
on, and is attached to the tool while carried. Every phase is retimed time-optimally
(:mod:`planners.motion.timing`)."""
from __future__ import annotations

import time

import numpy as np

from calibration.errors import InputError
from planners.actions import Action
from planners.motion.grasps import Grasps, HandGrasps, SuctionGrasps
from planners.motion.handover import HandOver
from planners.motion.ik import EETarget, seeds_toward, solve_ik
from planners.motion.pick_place import pick
from planners.motion.results import Phase, PlanFailure, PlanResult, end_configuration
from planners.motion.scene import PlanningScene
from planners.motion.scheduling import append, drive, two_picks
from planners.motion.state import MotionState
from planners.motion.steps import StepSolver
from planners.motion.trajopt import TrajOptOptions


class MotionPlanner:
    """The planner of one station's robots; subclasses choose how the tool grasps
    (``grasps_type``), which robots an action may use (:meth:`candidate_robots`) and where
    one arm hands an object to the other (``handover_point``, None: nowhere)."""

    grasps_type: type[Grasps]
    handover_point: tuple[float, float, float] | None = None

    def __init__(self, scene: PlanningScene, opts: TrajOptOptions = TrajOptOptions(), *, together: bool = True):
        self.scene = scene
        self.together = together  # two arms may move at once (:func:`~planners.motion.scheduling.two_picks`)
        self.grasps = self.grasps_type(scene)
        self.steps = StepSolver(scene, opts)
        self.hand_over = HandOver(self.steps, self.grasps, self.handover_point)

    def candidate_robots(self, action: Action) -> list[str]:
        return [r.name for r in self.scene.robots]

    def ik(self, robot: str, q: np.ndarray, p, scene: PlanningScene | None = None,
           margin: float = 0.01) -> np.ndarray | None:
        """A configuration of ``robot`` with the tool down at ``p`` in ``scene`` (default: the
        planner's), ``margin`` clear of it, or None."""
        return solve_ik(scene or self.scene, robot, EETarget(tuple(p)), seeds_toward(self.scene, robot, q, p),
                        min_distance=margin)

    def reaches(self, action: Action, state: MotionState) -> bool:
        """True when, for every object of ``action`` from ``state``, a robot the action may
        use passes :func:`~planners.motion.pick_place.pick`'s reach check of it and the target
        (inverse kinematics only: no motion is planned, no hand-over considered)."""
        q = self.scene.full_q(state.q)

        def reached(obj, robot):
            try:
                pick(self.grasps, action.target, state, obj, q, robot)
            except PlanFailure:
                return False
            return True
        return all(any(reached(obj, r) for r in self.candidate_robots(action)) for obj in action.objects)

    def plan(self, action: Action, state: MotionState) -> PlanResult:
        """Plan ``action`` from ``state``; a failure is a result with its reason."""
        t0 = time.perf_counter()
        q = self.scene.full_q(state.q)
        state.validate()
        stats: dict = {"phases": []}
        together = two_picks(self.steps, self.grasps, action, state, q, stats) if self.together else None
        if together is not None:
            return PlanResult(True, "ok", together, time.perf_counter() - t0, stats,
                              " and ".join(r.name for r in self.scene.robots))
        phases: list[Phase] = []
        robot = None
        try:
            for obj in action.objects:  # one after another
                robot, new, placed, yaw = self._plan_object(action, state, obj, q, stats)
                after = max((p.end for p in phases), default=0.0)
                for p in new:
                    p.start += after
                phases += new
                q = end_configuration(self.scene, q, new)
                state = state.moved(obj, placed, yaw)
        except PlanFailure as f:
            stats["detail"] = str(f)
            return PlanResult(False, f.reason, [], time.perf_counter() - t0, stats, robot)
        return PlanResult(True, "ok", phases, time.perf_counter() - t0, stats, robot)

    def _plan_object(self, action, state, obj, q, stats):
        """The robot, the phases, and the object's centre and yaw afterwards, of moving ``obj``:
        the first candidate robot that reaches it and the target, else a hand-over."""
        failures = []
        for robot in self.candidate_robots(action):
            try:
                steps, placed = pick(self.grasps, action.target, state, obj, q, robot)
            except PlanFailure as f:
                failures.append(f)
                continue
            phases: list[Phase] = []
            yaw = drive(steps, lambda step: append(self.steps, phases, [step], q, stats))
            return robot, phases, placed, yaw
        if failures and all(f.reason == "unreachable" for f in failures) and action.arm is None:
            handed = self.hand_over.plan(action.target, state, obj, q, stats)
            if handed is not None:
                return handed
        reason = next((f.reason for f in failures if f.reason != "unreachable"), "unreachable")
        raise PlanFailure(reason, "; ".join(map(str, failures)) or "no robot")


class BimanualPlanner(MotionPlanner):
    """Two iiwa7 arms with rigid hands (:class:`HandGrasps`): the named arm, or whichever reaches."""

    grasps_type = HandGrasps
    handover_point = (0.5, 0.0, 0.3)  # over the middle of the table, between the arms

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is None:
            return [r.name for r in self.scene.robots]
        named = [r.name for r in self.scene.robots if r.side == action.arm]
        if not named:
            raise InputError(f"no {action.arm} arm in this scene", field="arm")
        return named


class SuctionPlanner(MotionPlanner):
    """The UR5 with a suction cup (:class:`SuctionGrasps`)."""

    grasps_type = SuctionGrasps

    def candidate_robots(self, action: Action) -> list[str]:
        if action.arm is not None:
            raise InputError(f"this station has one arm; the action names the {action.arm!r} arm", field="arm")
        return [r.name for r in self.scene.robots]


def planner_for(station_name: str, scene: PlanningScene, **options) -> MotionPlanner:
    """The planner of a station: ``bimanual`` → :class:`BimanualPlanner`, else suction
    (``options``: :class:`MotionPlanner`'s keywords)."""
    return (BimanualPlanner if station_name == "bimanual" else SuctionPlanner)(scene, **options)
