"""One episode: task -> station + KnowNo planner + human + executive -> physical outcome.

:func:`run_episode` builds the Diagram, simulates until the planner has finished (all steps
done, the human halted, or an action failed), and judges two things, as the paper reports
both: *plan success* (every action taken was acceptable) and *task success* (the final
physical state satisfies the goal: the object is in the bin, on the plate, next to the
bowl, held out for the person). It can record the episode as self-contained Meshcat HTML.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from calibration.atomic import atomic_write
from calibration.conformal import CalibrationArtifact
from calibration.records import Record
from planners.actions import Action
from station.builder import Station, build_station
from station.simulate import make_simulator
from knowno_drake.executive import PlanLog, connect_to_station, executive_for
from knowno_drake.execute import SIM_S_PER_ACTION, simulate_until
from knowno_drake.human import HumanSystem, SimulatedHuman, acceptable_labels, is_acceptable
from knowno_drake.judge import goal_reached, snapshot
from knowno_drake.planner_system import (Decision, HelpQuery, HumanResponse, KnowNoPlanner,
                                         PlannerConfig, decisions_to_record)
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task
from knowno_drake.scene import station_config


@dataclass
class EpisodeResult:
    """What happened, for reports: decisions, the human's answers, plans and outcomes."""

    task: Task
    decisions: tuple[Decision, ...]
    answers: list[tuple[HelpQuery, HumanResponse]]
    plans: tuple[PlanLog, ...]
    plan_success: bool
    task_success: bool
    finish_reason: str
    final_positions: dict[str, tuple[float, float, float]]
    timings: dict[str, float]
    record: Record | None
    recording: Path | None = None

    @property
    def asked(self) -> bool:
        return any(d.asked for d in self.decisions)


def _judge(task: Task, decisions: tuple[Decision, ...], history: tuple[Action, ...],
           finished: str, station: Station, context, seed: int) -> tuple[bool, bool]:
    """Plan success: every step chose an acceptable action (carried out or not). Task
    success: the episode completed every step, nothing else moved, and the final state
    satisfies each goal."""
    setting = get_setting(task.setting)
    steps = max(setting.STEPS, 1)
    chosen = tuple(d.action for d in decisions)
    plan_ok = len(chosen) == steps and all(
        is_acceptable(a, setting.acceptable_at(task, chosen[:t])) for t, a in enumerate(chosen))
    task_ok = len(history) == steps and goal_reached(task, history, snapshot(station, context, finished), seed)
    return plan_ok, task_ok


def _record(task: Task, decisions: tuple[Decision, ...], history: tuple[Action, ...]) -> Record | None:
    setting = get_setting(task.setting)

    def true(d: Decision) -> list[str]:
        return acceptable_labels(d.mcqa.actions, d.mcqa.not_listed,
                                 setting.acceptable_at(task, history[:d.step]))
    if not decisions or any(not true(d) for d in decisions):
        return None
    return decisions_to_record(decisions, id=task.id, true_labels=true,
                               meta={"setting": task.setting, "category": task.category})


def run_episode(task: Task, *, artifact: CalibrationArtifact, mcqa: Callable, question: Callable,
                human: HumanSystem | None = None, meshcat: Meshcat | None = None,
                recording: Path | None = None, seed: int = 0,
                facts: Callable | None = None) -> EpisodeResult:
    """Simulate ``task`` through the full Diagram; ``human`` defaults to the simulated
    person of appendix A4. With ``recording`` (needs ``meshcat``) writes a Meshcat HTML.
    ``facts`` (observation -> facts) is the scene formulation's ``PlannerConfig.facts``."""
    t_start = time.perf_counter()
    setting = get_setting(task.setting)
    if meshcat is not None:
        meshcat.Delete()
    station = build_station(station_config(task, seed=seed), meshcat=meshcat)
    human = human or SimulatedHuman(lambda done: setting.acceptable_at(task, done))
    b = DiagramBuilder()
    sd = b.AddSystem(station.diagram)
    planner = b.AddSystem(KnowNoPlanner(PlannerConfig(
        setting=task.setting, artifact=artifact, mcqa=mcqa, question=question,
        places=tuple(task.places or setting.PLACES), max_steps=max(setting.STEPS, 1), seed=seed,
        facts=facts)))
    executive = b.AddSystem(executive_for(station))
    b.AddSystem(human)
    instruction = b.AddSystem(ConstantValueSource(AbstractValue.Make(task.instruction)))
    _wire(b, sd, planner, executive, human, instruction, station)
    diagram = b.Build()
    simulator = make_simulator(station, diagram)
    context = simulator.get_mutable_context()
    pc, ec = planner.GetMyContextFromRoot(context), executive.GetMyContextFromRoot(context)
    if recording is not None:
        station.visualizer.StartRecording(True)
    t_sim = time.perf_counter()
    finished = simulate_until(simulator, lambda: _finished(planner.planner_state(pc)),
                              SIM_S_PER_ACTION * max(setting.STEPS, 1))
    sim_wall = time.perf_counter() - t_sim
    ps, es = planner.planner_state(pc), executive.exec_state(ec)
    if recording is not None:
        _save_recording(station, meshcat, recording)
    plan_ok, task_ok = _judge(task, ps.decisions, ps.history, finished, station, context, seed)
    llm = sum(d.llm_s for d in ps.decisions)
    cp = sum(d.cp_s for d in ps.decisions)
    plan = sum(p.solve_time_s for p in es.plans)
    human_s = human.wait_s  # wall time the simulation waited for the person's answers
    timings = {"llm_s": llm, "cp_s": cp, "plan_s": plan, "human_s": human_s,
               "sim_s": max(sim_wall - llm - cp - plan - human_s, 0.0),
               "sim_time_s": context.get_time(), "total_s": time.perf_counter() - t_start}
    return EpisodeResult(
        task=task, decisions=ps.decisions, answers=list(human.answers), plans=es.plans,
        plan_success=plan_ok, task_success=task_ok, finish_reason=finished,
        final_positions={o: tuple(round(float(v), 3) for v in station.object_pose(context, o).translation())
                         for o in task.objects},
        timings=timings, record=_record(task, ps.decisions, ps.history),
        recording=recording)


def _finished(ps) -> str | None:
    """Why the planner finished, or None while it has not."""
    return ps.finish_reason if ps.phase == "finished" else None


def _wire(b: DiagramBuilder, sd, planner, executive, human, instruction, station: Station) -> None:
    b.Connect(sd.GetOutputPort("observation"), planner.GetInputPort("observation"))
    b.Connect(instruction.get_output_port(), planner.GetInputPort("instruction"))
    b.Connect(planner.GetOutputPort("help_query"), human.GetInputPort("help_query"))
    b.Connect(human.GetOutputPort("human_response"), planner.GetInputPort("human_response"))
    if human.HasInputPort("observation"):  # a human who looks at the scene (MeshcatHuman)
        b.Connect(sd.GetOutputPort("observation"), human.GetInputPort("observation"))
    b.Connect(planner.GetOutputPort("action"), executive.GetInputPort("action"))
    b.Connect(executive.GetOutputPort("execution_status"), planner.GetInputPort("execution_status"))
    connect_to_station(b, sd, executive, station)


def _save_recording(station: Station, meshcat: Meshcat, path: Path) -> None:
    station.visualizer.StopRecording()
    station.visualizer.PublishRecording()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as f:
        f.write(meshcat.StaticHtml())
