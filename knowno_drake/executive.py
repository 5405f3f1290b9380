"""The executive: turns the planner's action into motion and reports how it went.

On each new :class:`~knowno_drake.planner_system.PlannedAction` it asks the station's motion
planner for a plan from the measured joint positions and the observed objects, streams the
phases' joint trajectories to ``{robot}.position``, each from its start time (the two arms'
phases of a two-arm plan run at once), drives ``{gripper}.command`` with each phase's
gripper flag, and watches ``{gripper}.grasped``. It reports on ``execution_status``:
``done`` after the last phase has settled, or ``failed`` with the reason (the planner's
reason such as ``unreachable``, a rejected action, ``grasp failed`` or ``dropped object``).
A failed plan is a report, never an exception.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import EventStatus, LeafSystem

from calibration.errors import InputError
from planners.actions import Observation
from planners.motion.planner import MotionPlanner, planner_for
from planners.motion.results import Phase
from planners.motion.state import MotionState
from station.layout import planning_scene
from station.objects import get_object
from knowno_drake.planner_system import ExecutionStatus, PlannedAction

GRASP_CHECK_S = 0.25  # s of gripper-on before a missing seal counts as a failure
ROUND = ("cylinder", "sphere", "bowl")  # shapes whose footprint is a circle


@dataclass(frozen=True)
class Robot:
    """One arm the executive drives: model instance name, joints, gripper port prefix."""

    name: str
    home: tuple[float, ...]
    gripper: str


@dataclass(frozen=True)
class PlanLog:
    """What the motion planner said about one action (for reports and benchmarks)."""

    action_id: int
    success: bool
    reason: str
    solve_time_s: float
    robot: str | None
    duration_s: float


@dataclass(frozen=True)
class ExecState:
    action_id: int = 0  # the last action taken on
    phases: tuple[tuple[float, Phase], ...] = ()  # (start time, phase)
    end_time: float = 0.0
    hold: tuple[tuple[str, tuple[float, ...]], ...] = ()  # per robot, the last commanded q
    grasp_seen: frozenset[str] = frozenset()  # the robots whose seal has formed
    status: ExecutionStatus | None = None
    plans: tuple[PlanLog, ...] = ()


class Executive(LeafSystem):
    """Ports: inputs ``action``, ``observation``, ``{robot}.state_estimated``,
    ``{gripper}.grasped``; outputs ``{robot}.position``, ``{gripper}.command``,
    ``execution_status``."""

    def __init__(self, planner: MotionPlanner, robots: list[Robot], object_sizes: dict,
                 *, period_s: float = 0.01, settle_s: float = 0.5):
        super().__init__()
        self._planner, self._robots, self._sizes = planner, robots, dict(object_sizes)
        self._settle = settle_s
        self._action = self.DeclareAbstractInputPort("action", AbstractValue.Make(None))
        self._observation = self.DeclareAbstractInputPort("observation", AbstractValue.Make(Observation(())))
        self._measured = {r.name: self.DeclareVectorInputPort(f"{r.name}.state_estimated", 2 * len(r.home))
                          for r in robots}
        self._grasped = {r.gripper: self.DeclareVectorInputPort(f"{r.gripper}.grasped", 1) for r in robots}
        init = ExecState(hold=tuple((r.name, tuple(r.home)) for r in robots))
        self._state = self.DeclareAbstractState(AbstractValue.Make(init))
        deps = {self.time_ticket(), self.abstract_state_ticket(self._state)}
        for r in robots:
            self.DeclareVectorOutputPort(f"{r.name}.position", len(r.home),
                                         lambda c, out, r=r: out.SetFromVector(self._q_command(c, r.name)),
                                         prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort(f"{r.gripper}.command", 1,
                                         lambda c, out, r=r: out.SetAtIndex(0, float(self._gripper_on(c, r.name))),
                                         prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort("execution_status", lambda: AbstractValue.Make(None),
                                       lambda c, out: out.set_value(self.exec_state(c).status),
                                       prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)

    def exec_state(self, context) -> ExecState:
        return context.get_abstract_state(self._state).get_value()

    # -- outputs: pure functions of the state and the time ---------------------------------
    def _active(self, s: ExecState, robot: str, t: float) -> tuple[float, Phase] | None:
        """The last phase of ``robot`` that has started by ``t``."""
        started = [(t0, p) for t0, p in s.phases if p.robot == robot and t0 <= t]
        return started[-1] if started else None

    def _q_command(self, context, robot: str) -> np.ndarray:
        s, t = self.exec_state(context), context.get_time()
        active = self._active(s, robot, t)
        if active is None:
            return np.asarray(dict(s.hold)[robot], dtype=float)
        t0, phase = active
        traj = phase.trajectory
        return np.asarray(traj.value(min(t - t0, traj.end_time()))).ravel()

    def _gripper_on(self, context, robot: str) -> bool:
        s = self.exec_state(context)
        active = self._active(s, robot, context.get_time())
        return bool(active and active[1].gripper)

    # -- the update event -----------------------------------------------------------------
    def _update(self, context, state) -> EventStatus:
        s = self.exec_state(context)
        cmd: PlannedAction | None = self._action.Eval(context)
        t = context.get_time()
        if cmd is not None and cmd.id != s.action_id:
            nxt = self._start(context, s, cmd, t)
        elif s.status is not None and s.status.state == "running":
            nxt = self._watch(context, s, t)
        else:
            return EventStatus.Succeeded()
        if nxt is not s:
            state.get_mutable_abstract_state(self._state).set_value(nxt)
        return EventStatus.Succeeded()

    def _motion_state(self, context) -> MotionState:
        obs: Observation = self._observation.Eval(context)
        q = {r.name: np.asarray(self._measured[r.name].Eval(context))[:len(r.home)] for r in self._robots}
        return MotionState(q=q, object_poses={o.name: RigidTransform(RollPitchYaw(0, 0, o.yaw), o.position)
                                              for o in obs.objects},
                           object_sizes={o.name: self._sizes[o.name] for o in obs.objects if o.name in self._sizes},
                           suction_points={o.name: o.suction_point for o in obs.objects if o.suction_point},
                           round=round_objects(o.name for o in obs.objects))

    def _start(self, context, s: ExecState, cmd: PlannedAction, t: float) -> ExecState:
        hold = self._holds(context)
        t0 = time.perf_counter()
        try:
            plan = self._planner.plan(cmd.action, self._motion_state(context))
        except InputError as e:  # an action the station cannot mean (unknown target, arm)
            log = PlanLog(cmd.id, False, f"rejected: {e}", time.perf_counter() - t0, None, 0.0)
            return replace(s, action_id=cmd.id, phases=(), hold=hold, plans=s.plans + (log,),
                           status=ExecutionStatus(cmd.id, "failed", log.reason))
        log = PlanLog(cmd.id, plan.success, plan.reason, plan.solve_time_s, plan.robot,
                      plan.duration if plan.success else 0.0)
        if not plan.success:
            detail = plan.solver_stats.get("detail")
            return replace(s, action_id=cmd.id, phases=(), hold=hold, plans=s.plans + (log,),
                           status=ExecutionStatus(cmd.id, "failed", plan.reason + (f" ({detail})" if detail else "")))
        phases = tuple((t + p.start, p) for p in plan.trajectories)
        return ExecState(action_id=cmd.id, phases=phases, end_time=t + plan.duration, hold=hold,
                         status=ExecutionStatus(cmd.id, "running"), plans=s.plans + (log,))

    def _holds(self, context) -> tuple:
        """Every robot's commanded position now (so a new plan starts where the last ended)."""
        return tuple((r.name, tuple(self._q_command(context, r.name))) for r in self._robots)

    def _watch(self, context, s: ExecState, t: float) -> ExecState:
        for r in self._robots:
            grasped = self._grasped[r.gripper].Eval(context)[0] > 0.5
            if grasped and r.name not in s.grasp_seen:
                s = replace(s, grasp_seen=s.grasp_seen | {r.name})
            on_since = self._gripper_on_since(s, r.name, t)
            if on_since is not None and t - on_since > GRASP_CHECK_S and not grasped:
                reason = "dropped object" if r.name in s.grasp_seen else "grasp failed"
                return self._stop(context, s, t, ExecutionStatus(s.action_id, "failed", reason))
        if t >= s.end_time + self._settle:
            return self._stop(context, s, t, ExecutionStatus(s.action_id, "done"))
        return s

    def _gripper_on_since(self, s: ExecState, robot: str, t: float) -> float | None:
        """When the current run of gripper-on phases of ``robot`` began (None if off now)."""
        since = None
        for t0, p in s.phases:
            if p.robot != robot or t0 > t:
                continue
            since = (since if since is not None else t0) if p.gripper else None
        return since

    def _stop(self, context, s: ExecState, t: float, status: ExecutionStatus) -> ExecState:
        """Freeze every arm where it is commanded now; keep a held object held."""
        hold = self._holds(context)
        keep = tuple((t0, p) for t0, p in s.phases if p.gripper and self._active(s, p.robot, t) == (t0, p))
        frozen = tuple((t, replace(p, trajectory=_Constant(dict(hold)[p.robot]))) for _, p in keep)
        return replace(s, phases=frozen, hold=hold, status=status)


class _Constant:
    """A trajectory that stays at ``q`` (what a stopped arm holds, gripper flag kept)."""

    def __init__(self, q):
        self._q = np.asarray(q, dtype=float).reshape(-1, 1)

    def value(self, t):
        return self._q

    def end_time(self) -> float:
        return 0.0


def object_sizes(names) -> dict[str, tuple[float, float, float]]:
    """Full extents (x, y, z) of the station's objects, as the motion planner wants them."""
    return {n: get_object(n).extent for n in names}


def round_objects(names) -> frozenset[str]:
    """The station's objects among ``names`` whose footprint is a circle (``ROUND`` shapes)."""
    return frozenset(n for n in names if get_object(n).shape in ROUND)


def executive_for(station, planner: MotionPlanner | None = None) -> Executive:
    """The executive of a built station: its arms, its objects' sizes, and ``planner``
    (default: the station's own, :func:`~planners.motion.planner.planner_for`)."""
    name = station.config.station
    return Executive(planner or planner_for(name, planning_scene(name)),
                     [Robot(r.name, r.home, station.grippers[r.name]) for r in station.robots],
                     object_sizes(o.name for o in station.config.objects))


def connect_to_station(builder, station_system, executive: Executive, station) -> None:
    """Wire ``executive`` to the station Diagram ``station_system`` (built as ``station``):
    the observation, and per arm its state, position command, suction command and grasp."""
    builder.Connect(station_system.GetOutputPort("observation"), executive.GetInputPort("observation"))
    for r in station.robots:
        g = station.grippers[r.name]
        builder.Connect(station_system.GetOutputPort(f"{r.name}.state_estimated"),
                        executive.GetInputPort(f"{r.name}.state_estimated"))
        builder.Connect(executive.GetOutputPort(f"{r.name}.position"), station_system.GetInputPort(f"{r.name}.position"))
        builder.Connect(executive.GetOutputPort(f"{g}.command"), station_system.GetInputPort(f"{g}.command"))
        builder.Connect(station_system.GetOutputPort(f"{g}.grasped"), executive.GetInputPort(f"{g}.grasped"))
