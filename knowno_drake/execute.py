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
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem

from calibration.errors import InputError
from planners.actions import Action
from station.builder import build_station
from knowno_drake.executive import connect_to_station, executive_for
from knowno_drake.journal import Journal
from knowno_drake.judge import FinalState, snapshot
from knowno_drake.planner_system import ExecutionStatus, PlannedAction
from knowno_drake.provenance import code_version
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
    simulator = Simulator(b.Build())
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


class ExecutionCache:
    """Final states by :attr:`ExecTask.key`, journalled in ``path`` (JSONL)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

        def parse(line: str, n: int):
            try:
                row = json.loads(line)
                return row["key"], row
            except (json.JSONDecodeError, KeyError, TypeError):
                raise InputError("not an execution line (the file is not an execution cache)",
                                 path=str(self.path), line=n) from None
        self._journal = Journal(self.path, parse)
        self.rows = dict(self._journal.entries)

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
        return FinalState.from_dict(self.rows[job.key]["state"])

    def code_versions(self) -> list[dict]:
        """The distinct code versions that produced the cached states."""
        seen = {json.dumps(r["code"], sort_keys=True) for r in self.rows.values()}
        return [json.loads(c) for c in sorted(seen)]
