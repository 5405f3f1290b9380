"""One episode: scenario -> station + KnowNo planner + human + executive -> physical outcome.

:func:`run_episode` builds the Diagram, simulates until the planner has finished (all steps
done, the human halted, or an action failed), and judges two things, as the paper reports
both: *plan success* (every action taken was acceptable) and *task success* (the final
physical state satisfies the goal: the object is in the bin, on the plate, next to the
bowl, held out for the person). It can record the episode as self-contained Meshcat HTML.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from calibration.atomic import atomic_write
from calibration.conformal import CalibrationArtifact
from calibration.records import Record
from planners.actions import Action
from planners.motion.planner import RELATIONS, planner_for
from station.builder import Station, build_station
from station.layout import planning_scene
from station.objects import get_object
from station.scenario import RandomPlacement, parse_scenario
from knowno_drake.executive import Executive, PlanLog, Robot, object_sizes
from knowno_drake.human import HumanSystem, SimulatedHuman, acceptable_labels, is_acceptable
from knowno_drake.planner_system import (Decision, HelpQuery, HumanResponse, KnowNoPlanner,
                                         PlannerConfig, decisions_to_record)
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Scenario, entry_objects

STATION_OF = {"tabletop": "tabletop", "sorting": "tabletop", "bimanual": "bimanual", "kitchen": "kitchen"}
CHUNK_S = 0.25  # simulated seconds between checks for the end of the episode
SIM_S_PER_STEP = 30.0  # a step that has not ended after this long is cut off


@dataclass
class EpisodeResult:
    """What happened, for reports: decisions, the human's answers, plans and outcomes."""

    scenario: Scenario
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


PLACEMENT_GAP = RandomPlacement().min_gap
BIMANUAL_DEPTHS = (0.38, 0.59)  # station x where the iiwas reach tool-down


def _bimanual_xy(across: float, away: float) -> list[float]:
    """Station (x, y) of a bimanual setting position: ``across`` the table (left < 0, the
    left arm's side, station +y) and ``away`` from the arms in [0.3, 0.6], mapped into the
    depths where the iiwas reach tool-down (an object next to an arm's base is too close)."""
    lo, hi = BIMANUAL_DEPTHS
    return [lo + (away - 0.3) / 0.3 * (hi - lo), -across]


def _clear_of(name: str, across: float, away: float,
              placed: list[tuple[str, list[float]]]) -> list[float]:
    """The station (x, y) of a bimanual position, or the nearest one where ``name``
    overlaps no object in ``placed`` and the same arms reach it (the sampler draws the
    positions independently; only which arms reach an object carries meaning)."""
    bimanual = get_setting("bimanual")
    arms = bimanual.reachable_arms(across)

    def free(p):
        return all(math.dist(p, q) >= get_object(name).footprint_radius
                   + get_object(other).footprint_radius + PLACEMENT_GAP for other, q in placed)
    want = _bimanual_xy(across, away)
    candidates = [[float(x), -float(a)] for x in np.linspace(*BIMANUAL_DEPTHS, 8)
                  for a in np.linspace(-bimanual.HALF_WIDTH, bimanual.HALF_WIDTH, 31)
                  if bimanual.reachable_arms(a) == arms]
    return next((p for p in [want, *sorted(candidates, key=lambda p: math.dist(p, want))]
                 if free(p)), want)


def station_scenario(scenario: Scenario, *, seed: int = 0):
    """The station config of ``scenario``: its objects (bimanual ones where the setting put
    them, moved off each other where they overlap; the rest at seeded random places), no
    cameras (the oracle observes)."""
    positions, placed = scenario.meta.get("positions", {}), []
    for o in scenario.objects:
        if o in positions:
            placed.append((o, _clear_of(o, *positions[o], placed)))
    where = dict(placed)
    objects = [{"name": o, **({"position": where[o]} if o in where else {})}
               for o in scenario.objects]
    return parse_scenario({"station": STATION_OF[scenario.setting], "objects": objects, "cameras": [],
                           "random_placement": {"seed": seed}}, path=f"scenario {scenario.id}")


def _near_place(place, p: np.ndarray) -> bool:
    """``p`` (an object's centre) rests in ``place``: inside a bin's or drawer's footprint,
    near a plate's or area's centre, between its floor and a little above its release height."""
    d = p[:2] - np.asarray(place.position[:2])
    in_xy = np.max(np.abs(d)) < 0.14 if place.name.endswith(("bin", "drawer")) else np.hypot(*d) < 0.1
    return bool(in_xy and place.position[2] - 0.05 <= p[2] <= place.position[2] + place.release_height + 0.2)


def _held_for(station: Station, context, obj: str, place, arm: str | None) -> bool:
    """``obj`` is held out at a hold place (pick-up, hand-over) by an arm that may serve it."""
    return any(station.held_object(context, r.name) == obj and place.side in (None, r.side)
               and arm in (None, r.side) for r in station.robots)


def entry_satisfied(station: Station, context, entry: dict) -> bool:
    """Whether the physical state in ``context`` satisfies one acceptable entry."""
    target = entry["target"]
    places = [q for q in station.scenario.layout.places if q.name == target]
    for obj in entry_objects(entry):
        p = station.object_pose(context, obj).translation()
        if places:
            ok = any(_held_for(station, context, obj, q, entry.get("arm")) if q.hold else _near_place(q, p)
                     for q in places)
        else:
            ok = _relation_satisfied(station, context, target, p)
        if not ok:
            return False
    return True


def _relation_satisfied(station: Station, context, target: str, p: np.ndarray) -> bool:
    for rel, (dx, dy) in RELATIONS.items():
        if target.startswith(rel + " "):
            d = p[:2] - station.object_pose(context, target[len(rel) + 1:]).translation()[:2]
            if rel == "next to":
                return bool(0.04 < np.hypot(*d) < 0.3)
            along, across = d @ (dx, dy), abs(d @ (-dy, dx))
            return bool(0.04 < along < 0.3 and across < 0.1)
    ref = target[3:] if target.startswith(("on ", "in ")) else target
    r = station.object_pose(context, ref).translation()
    return bool(np.hypot(*(p[:2] - r[:2])) < 0.07 and p[2] > r[2] - 0.01)


def _judge(scenario: Scenario, decisions: tuple[Decision, ...], history: tuple[Action, ...],
           finished: str, station: Station, context) -> tuple[bool, bool]:
    """Plan success: every step chose an acceptable action (carried out or not). Task
    success: the episode completed and the final state satisfies each step's goal."""
    setting = get_setting(scenario.setting)
    steps = max(setting.STEPS, 1)
    chosen = tuple(d.action for d in decisions)
    plan_ok = len(chosen) == steps and all(
        is_acceptable(a, setting.acceptable_at(scenario, chosen[:t])) for t, a in enumerate(chosen))
    task_ok = all(any(entry_satisfied(station, context, e) for e in setting.acceptable_at(scenario, history[:t]))
                  for t in range(steps)) and finished == "all steps done"
    return plan_ok, task_ok


def _record(scenario: Scenario, decisions: tuple[Decision, ...], history: tuple[Action, ...]) -> Record | None:
    setting = get_setting(scenario.setting)

    def true(d: Decision) -> list[str]:
        return acceptable_labels(d.mcqa.actions, d.mcqa.not_listed,
                                 setting.acceptable_at(scenario, history[:d.step]))
    if not decisions or any(not true(d) for d in decisions):
        return None
    return decisions_to_record(decisions, id=scenario.id, true_labels=true,
                               meta={"setting": scenario.setting, "category": scenario.category})


def backend_mcqa(backend) -> Callable:
    """The planner's MCQA function on ``backend``: done actions go to the prompt as text."""
    from planners.llm.grammar import render_action
    from planners.llm.mcqa import run_mcqa

    def mcqa(*, setting: str, history: tuple[Action, ...] = (), **kw):
        return run_mcqa(backend, setting=setting, history=[render_action(a, setting) for a in history], **kw)
    return mcqa


def run_episode(scenario: Scenario, *, artifact: CalibrationArtifact, mcqa: Callable, question: Callable,
                human: HumanSystem | None = None, meshcat: Meshcat | None = None,
                recording: Path | None = None, seed: int = 0) -> EpisodeResult:
    """Simulate ``scenario`` through the full Diagram; ``human`` defaults to the simulated
    person of appendix A4. With ``recording`` (needs ``meshcat``) writes a Meshcat HTML."""
    t_start = time.perf_counter()
    setting = get_setting(scenario.setting)
    if meshcat is not None:
        meshcat.Delete()
    station = build_station(station_scenario(scenario, seed=seed), meshcat=meshcat)
    name = station.scenario.station
    human = human or SimulatedHuman(lambda done: setting.acceptable_at(scenario, done))
    b = DiagramBuilder()
    sd = b.AddSystem(station.diagram)
    planner = b.AddSystem(KnowNoPlanner(PlannerConfig(
        setting=scenario.setting, artifact=artifact, mcqa=mcqa, question=question,
        places=tuple(scenario.places or setting.PLACES), max_steps=max(setting.STEPS, 1), seed=seed)))
    executive = b.AddSystem(Executive(planner_for(name, planning_scene(name)),
                                      [Robot(r.name, r.home, station.grippers[r.name]) for r in station.robots],
                                      object_sizes(scenario.objects)))
    b.AddSystem(human)
    instruction = b.AddSystem(ConstantValueSource(AbstractValue.Make(scenario.instruction)))
    _wire(b, sd, planner, executive, human, instruction, station)
    diagram = b.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    pc, ec = planner.GetMyContextFromRoot(context), executive.GetMyContextFromRoot(context)
    if recording is not None:
        station.visualizer.StartRecording(True)
    t_sim = time.perf_counter()
    limit = SIM_S_PER_STEP * max(setting.STEPS, 1)
    while planner.planner_state(pc).phase != "finished" and context.get_time() < limit:
        simulator.AdvanceTo(context.get_time() + CHUNK_S)
    sim_wall = time.perf_counter() - t_sim
    ps, es = planner.planner_state(pc), executive.exec_state(ec)
    finished = ps.finish_reason or f"cut off after {limit:g} s of simulated time"
    if recording is not None:
        _save_recording(station, meshcat, recording)
    plan_ok, task_ok = _judge(scenario, ps.decisions, ps.history, finished, station, context)
    llm = sum(d.llm_s for d in ps.decisions)
    cp = sum(d.cp_s for d in ps.decisions)
    plan = sum(p.solve_time_s for p in es.plans)
    human_s = human.wait_s  # wall time the simulation waited for the person's answers
    timings = {"llm_s": llm, "cp_s": cp, "plan_s": plan, "human_s": human_s,
               "sim_s": max(sim_wall - llm - cp - plan - human_s, 0.0),
               "sim_time_s": context.get_time(), "total_s": time.perf_counter() - t_start}
    return EpisodeResult(
        scenario=scenario, decisions=ps.decisions, answers=list(human.answers), plans=es.plans,
        plan_success=plan_ok, task_success=task_ok, finish_reason=finished,
        final_positions={o: tuple(round(float(v), 3) for v in station.object_pose(context, o).translation())
                         for o in scenario.objects},
        timings=timings, record=_record(scenario, ps.decisions, ps.history),
        recording=recording)


def _wire(b: DiagramBuilder, sd, planner, executive, human, instruction, station: Station) -> None:
    b.Connect(sd.GetOutputPort("observation"), planner.GetInputPort("observation"))
    b.Connect(sd.GetOutputPort("observation"), executive.GetInputPort("observation"))
    b.Connect(instruction.get_output_port(), planner.GetInputPort("instruction"))
    b.Connect(planner.GetOutputPort("help_query"), human.GetInputPort("help_query"))
    b.Connect(human.GetOutputPort("human_response"), planner.GetInputPort("human_response"))
    if human.HasInputPort("observation"):  # a human who looks at the scene (MeshcatHuman)
        b.Connect(sd.GetOutputPort("observation"), human.GetInputPort("observation"))
    b.Connect(planner.GetOutputPort("action"), executive.GetInputPort("action"))
    b.Connect(executive.GetOutputPort("execution_status"), planner.GetInputPort("execution_status"))
    for r in station.robots:
        g = station.grippers[r.name]
        b.Connect(sd.GetOutputPort(f"{r.name}.state_estimated"), executive.GetInputPort(f"{r.name}.state_estimated"))
        b.Connect(executive.GetOutputPort(f"{r.name}.position"), sd.GetInputPort(f"{r.name}.position"))
        b.Connect(executive.GetOutputPort(f"{g}.command"), sd.GetInputPort(f"{g}.command"))
        b.Connect(sd.GetOutputPort(f"{g}.grasped"), executive.GetInputPort(f"{g}.grasped"))


def _save_recording(station: Station, meshcat: Meshcat, path: Path) -> None:
    station.visualizer.StopRecording()
    station.visualizer.PublishRecording()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as f:
        f.write(meshcat.StaticHtml())
