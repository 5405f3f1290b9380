"""Physics of given actions, without the LLM: task + actions -> the final physical state.

:func:`simulate_until` is the one simulation loop (episodes use it too). :func:`run_actions`
builds a station, feeds the actions one after another to the executive (motion planning,
trajectory streaming, suction) and simulates until the last one is done or one fails;
:func:`execute` does so for a task and returns a :class:`~knowno_drake.judge.FinalState`
snapshot, which :mod:`knowno_drake.judge` judges without the plant. :class:`ExecutionCache`
runs each distinct (task, actions, seed) once, journalled on disk (resumable), on any
executor.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Callable, Literal, Sequence

from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from calibration.errors import InputError, describe_validation
from planners.actions import Action
from station.builder import build_station
from station.layout import STATIONS
from station.objects import get_object
from station.simulate import make_simulator
from knowno_drake.executive import connect_to_station, executive_for
from knowno_drake.journal import Journal
from knowno_drake.judge import FinalState, snapshot
from knowno_drake.planner_system import ExecutionStatus, PlannedAction
from knowno_drake.provenance import code_version
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task
from knowno_drake.scene import station_config

SIM_S_PER_ACTION = 30.0  # an action (an episode's step) not ended after this long is cut off
CHUNK_S = 0.25  # simulated seconds between checks for the end


def simulate_until(simulator: Simulator, done: Callable[[], str | None], limit: float) -> str:
    """Advance ``simulator`` in :data:`CHUNK_S` chunks until ``done()`` gives why it
    finished, or ``limit`` simulated seconds have passed; returns that reason, the cut-off,
    or, when the physics diverged (a non-finite pose), "simulation failed: ..."."""
    context = simulator.get_context()
    while (finish := done()) is None and context.get_time() < limit:
        try:
            simulator.AdvanceTo(context.get_time() + CHUNK_S)
        except RuntimeError as e:
            return f"simulation failed: {str(e).splitlines()[0]}"
    return finish or f"cut off after {limit:g} s of simulated time"


@dataclass(frozen=True)
class _ReplayState:
    index: int = 0  # the action being carried out
    finish: str | None = None


class ActionReplay(LeafSystem):
    """Sends ``actions`` to the executive in order, each after the last is done; stops at
    the first failure. Ports: input ``execution_status``, output ``action``."""

    def __init__(self, actions: Sequence[Action], period_s: float = 0.05):
        super().__init__()
        self._actions = tuple(actions)
        self._status = self.DeclareAbstractInputPort("execution_status", AbstractValue.Make(None))
        self._state = self.DeclareAbstractState(AbstractValue.Make(_ReplayState()))
        self.DeclareAbstractOutputPort("action", lambda: AbstractValue.Make(None), self._action,
                                       prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)

    def replay_state(self, context) -> _ReplayState:
        return context.get_abstract_state(self._state).get_value()

    def _action(self, context, out) -> None:
        s = self.replay_state(context)
        out.set_value(None if s.finish else
                      PlannedAction(s.index + 1, s.index, self._actions[s.index], None, asked=False))

    def _update(self, context, state) -> EventStatus:
        s = self.replay_state(context)
        st: ExecutionStatus | None = self._status.Eval(context)
        if s.finish or st is None or st.action_id != s.index + 1 or st.state == "running":
            return EventStatus.Succeeded()
        if st.state == "done":
            nxt = _ReplayState(s.index + 1, "all steps done" if s.index + 1 == len(self._actions) else None)
        else:
            nxt = replace(s, finish=f"execution failed: {st.reason}")
        state.get_mutable_abstract_state(self._state).set_value(nxt)
        return EventStatus.Succeeded()


@dataclass
class Run:
    """A station that carried out actions: the built station, the simulation's root
    context, why it finished ("all steps done" or the failure), the executive's plan logs,
    the objects' start positions and the timings (planning, simulated and wall-clock s)."""

    station: object
    context: object
    finish: str
    plans: tuple
    start: dict
    timings: dict

    def final_state(self) -> FinalState:
        return snapshot(self.station, self.context, self.finish)

    def moved(self, name: str) -> float:
        """How far object ``name`` ended from where it started (m)."""
        now = self.station.object_pose(self.context, name).translation()
        return float(sum((a - b) ** 2 for a, b in zip(now, self.start[name])) ** 0.5)


def run_actions(config, actions: Sequence[Action], *, planner=None) -> Run:
    """Carry out ``actions`` one after another in the station of ``config`` (a
    :class:`station.scenario.StationConfig`) with ``planner`` (default: the station's
    :func:`~planners.motion.planner.planner_for`), until the last is done or one fails."""
    if not actions:
        raise InputError("nothing to execute: no actions", field="actions")
    t0 = time.perf_counter()
    station = build_station(config)
    b = DiagramBuilder()
    sd = b.AddSystem(station.diagram)
    replay = b.AddSystem(ActionReplay(actions))
    executive = b.AddSystem(executive_for(station, planner))
    b.Connect(replay.GetOutputPort("action"), executive.GetInputPort("action"))
    b.Connect(executive.GetOutputPort("execution_status"), replay.GetInputPort("execution_status"))
    connect_to_station(b, sd, executive, station)
    simulator = make_simulator(station, b.Build())
    context = simulator.get_mutable_context()
    start = {n: tuple(station.object_pose(context, n).translation()) for n in station.object_bodies}
    rc = replay.GetMyContextFromRoot(context)
    finish = simulate_until(simulator, lambda: replay.replay_state(rc).finish,
                            SIM_S_PER_ACTION * len(actions))
    plans = executive.exec_state(executive.GetMyContextFromRoot(context)).plans
    timings = {"plan_s": sum(p.solve_time_s for p in plans), "sim_time_s": context.get_time(),
               "total_s": time.perf_counter() - t0}
    return Run(station, context, finish, plans, start, timings)


def execute(task: Task, actions: Sequence[Action], seed: int) -> tuple[FinalState, dict]:
    """Carry out ``actions`` in ``task``'s station (objects placed with ``seed``): the
    final state and the timings."""
    run = run_actions(station_config(task, seed=seed), actions)
    return run.final_state(), run.timings


@dataclass(frozen=True)
class ExecTask:
    """One distinct execution: picklable for executors."""

    task: Task
    actions: tuple[Action, ...]
    seed: int

    @property
    def key(self) -> str:
        text = json.dumps({"scenario": self.task.to_dict(), "seed": self.seed,  # the cache's key format
                           "actions": [a.to_dict() for a in self.actions]}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def run_task(job: ExecTask) -> dict:
    """A journal line's content for ``job`` (top level: runs in worker processes)."""
    state, timings = execute(job.task, job.actions, job.seed)
    return {"key": job.key, "id": job.task.id, "seed": job.seed,
            "actions": [a.to_dict() for a in job.actions], "state": state.to_dict(),
            "timings": timings, "code": code_version()}


class _Line(BaseModel):
    model_config = ConfigDict(extra="forbid")


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class _ObjectLine(_Line):
    position: Vec3
    z_row: Vec3
    held_by: Literal["left", "right", ""] | None


class _StateLine(_Line):
    station: str
    objects: dict[str, _ObjectLine]
    finish: str

    @field_validator("station")
    @classmethod
    def _station(cls, station):
        if station not in STATIONS:
            raise ValueError(f"unknown station {station!r} (known: {', '.join(STATIONS)})")
        return station

    @field_validator("objects")
    @classmethod
    def _known(cls, objects):
        for name in objects:
            get_object(name, field="objects")  # InputError naming the known ones
        return objects

    @model_validator(mode="after")
    def _finite(self):
        """Numbers are finite, unless the simulation failed (its poses may be NaN)."""
        if not self.finish.startswith("simulation failed"):
            for name, o in self.objects.items():
                if not all(math.isfinite(v) for v in (*o.position, *o.z_row)):
                    raise ValueError(f"object {name!r} has a non-finite pose, and the run "
                                     f"did not fail ({self.finish!r})")
        return self


class _ActionLine(_Line):
    objects: list[str] = Field(min_length=1)
    target: str
    arm: Literal["left", "right"] | None


class CacheLine(_Line):
    """One line of an execution cache: a run's identity, its actions and final state."""

    key: str
    id: str
    seed: int
    actions: list[_ActionLine] = Field(min_length=1)
    state: _StateLine
    timings: dict[str, float]
    code: dict

    @model_validator(mode="after")
    def _moved_objects_seen(self):
        missing = [o for a in self.actions for o in a.objects if o not in self.state.objects]
        if missing:
            raise ValueError(f"the state has no {missing[0]!r}, which its actions move")
        return self


def parse_cache_line(line: str, *, path: str, n: int) -> dict:
    """A validated execution-cache line as its dict; InputError naming path, line and field."""
    try:
        row = json.loads(line)
    except json.JSONDecodeError:
        raise InputError("not an execution line (the file is not an execution cache)",
                         path=path, line=n) from None
    try:
        CacheLine.model_validate(row)
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, path=path, line=n, field=field) from None
    return row


class ExecutionCache:
    """Final states by :attr:`ExecTask.key`, journalled in ``path`` (JSONL); every line is
    validated (:class:`CacheLine`) and a key has one state."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._journal = Journal(self.path, lambda line, n: (n, parse_cache_line(line, path=str(self.path), n=n)))
        self.rows, self._lines = {}, {}
        for n, row in self._journal.entries:
            seen = self.rows.setdefault(row["key"], row)
            self._lines.setdefault(row["key"], n)
            if seen["state"] != row["state"]:
                raise InputError(f"key {row['key']} has another state than on line "
                                 f"{self._lines[row['key']]}", path=str(self.path), line=n, field="state")

    def run(self, tasks: Sequence[ExecTask], executor, progress=lambda n=1: None) -> None:
        """Run the tasks not yet cached (each distinct one once), journalling each at once."""
        todo = list({t.key: t for t in tasks if t.key not in self.rows}.values())
        progress(len({t.key for t in tasks}) - len(todo))
        with self._journal:
            for _, row in executor.run(run_task, todo):
                self._journal.append(json.dumps(row))
                self.rows[row["key"]] = row
                progress(1)

    def state(self, job: ExecTask) -> FinalState:
        """The cached final state of ``job``; InputError when it is of another station."""
        state = FinalState.from_dict(self.rows[job.key]["state"])
        station = get_setting(job.task.setting).STATION
        if state.station != station:
            raise InputError(f"the state of {job.task.id} is of station {state.station!r}, not "
                             f"{station!r}", path=str(self.path), line=self._lines.get(job.key),
                             field="state.station")
        return state

    def code_versions(self) -> list[dict]:
        """The distinct code versions that produced the cached states."""
        seen = {json.dumps(r["code"], sort_keys=True) for r in self.rows.values()}
        return [json.loads(c) for c in sorted(seen)]
