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
from planners.motion.geometry import WALL
from planners.motion.planner import RELATION_ALONG, RELATIONS, relation_holds
from station.builder import Station, build_station
from station.layout import station as station_layout
from station.objects import get_object
from station.scenario import RandomPlacement, parse_scenario
from knowno_drake.executive import PlanLog, connect_to_station, executive_for
from knowno_drake.execute import FinalState, ObjectState, snapshot
from knowno_drake.human import HumanSystem, SimulatedHuman, acceptable_labels, is_acceptable
from knowno_drake.planner_system import (Decision, HelpQuery, HumanResponse, KnowNoPlanner,
                                         PlannerConfig, decisions_to_record)
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.base import Task, entry_objects

STATION_OF = {"tabletop": "tabletop", "sorting": "tabletop", "bimanual": "bimanual", "kitchen": "kitchen"}
CHUNK_S = 0.25  # simulated seconds between checks for the end of the episode
SIM_S_PER_STEP = 30.0  # a step that has not ended after this long is cut off


@dataclass
class EpisodeResult:
    """What happened, for reports: decisions, the human's answers, plans and outcomes."""

    scenario: Task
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


def station_config(scenario: Task, *, seed: int = 0):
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


# Tolerances of the success judge (m): what a person glancing at the scene would accept.
REST_TOL = 0.015  # an object's bottom this close to a surface rests on it
UPRIGHT_COS = 0.94  # about 20 degrees of tilt: more is knocked over
SURFACE_RADIUS = 0.1  # "on" a flat place (plate, cooktop, tray): centre within this of it


def _half_height(name: str, o: ObjectState) -> float:
    """Half the world-z extent of ``name`` in its final orientation."""
    return 0.5 * float(np.abs(np.asarray(o.z_row)) @ np.asarray(get_object(name).extent))


def _bottom(name: str, o: ObjectState) -> float:
    return o.position[2] - _half_height(name, o)


def _top(name: str, o: ObjectState) -> float:
    return o.position[2] + _half_height(name, o)


def knocked_over(name: str, o: ObjectState) -> bool:
    """Lying on its side: a sphere or cube cannot be; a rod (axis along body x) is when its
    axis tilts up; anything else when its body z axis tilts more than ~20 degrees."""
    spec = get_object(name)
    if spec.shape == "sphere" or (spec.shape == "box" and len(set(spec.extent)) == 1):
        return False
    if spec.shape == "rod":
        return abs(o.z_row[0]) > math.sqrt(1 - UPRIGHT_COS ** 2)
    return o.z_row[2] < UPRIGHT_COS


def _in_container(layout, place, name: str, o: ObjectState) -> bool:
    """Inside a bin's or drawer's walls and resting on its floor (held above it, or dropped
    beside it, is not in it)."""
    floor = next(b for b in layout.fixtures if b.name == f"{place.container or place.name}/floor")
    inner = np.asarray(floor.size[:2]) / 2 - WALL
    inside = np.all(np.abs(np.asarray(o.position[:2]) - floor.center[:2]) < inner)
    floor_top = floor.center[2] + floor.size[2] / 2
    return bool(inside and o.held_by is None and _bottom(name, o) <= floor_top + REST_TOL)


def _on_surface(place, name: str, o: ObjectState) -> bool:
    """Upright on a flat place (a plate, the cooktop, the microwave's tray), near its centre."""
    near = math.dist(o.position[:2], place.position[:2]) < SURFACE_RADIUS
    return bool(near and o.held_by is None and not knocked_over(name, o)
                and abs(_bottom(name, o) - place.position[2]) <= REST_TOL)


def _held_for(o: ObjectState, place, arm: str | None) -> bool:
    """Held out at a hold place (pick-up, hand-over) by an arm that may serve it."""
    return o.held_by is not None and place.side in (None, o.held_by or None) \
        and arm in (None, o.held_by or None)


def _on_table(name: str, o: ObjectState) -> bool:
    """Upright on the table itself (z = 0), so not on top of anything else."""
    return o.held_by is None and not knocked_over(name, o) and _bottom(name, o) <= REST_TOL


def _by_relation(rel: str, ref: ObjectState, name: str, o: ObjectState) -> bool:
    """``rel`` ("behind", "left of", ...) of the reference, and on the table."""
    dx, dy = RELATIONS[rel]
    d = np.asarray(o.position[:2]) - ref.position[:2]
    if rel == "next to":
        placed = RELATION_ALONG[0] < np.hypot(*d) < RELATION_ALONG[1]
    else:
        along, across = d @ (dx, dy), abs(d @ (-dy, dx))
        placed = relation_holds(along, across)
    return bool(placed and _on_table(name, o))


def _rests_on(name: str, o: ObjectState, below: str, b: ObjectState) -> bool:
    """Upright on top of ``below`` (inside it, for a bowl), over its footprint."""
    radius = max(get_object(below).footprint_radius, 0.03)
    over = math.dist(o.position[:2], b.position[:2]) < radius
    bottom = _bottom(name, o)
    if get_object(below).shape == "bowl":
        level = _bottom(below, b) - REST_TOL <= bottom <= _top(below, b) + REST_TOL
    else:
        level = abs(bottom - _top(below, b)) <= REST_TOL
    return bool(over and level and o.held_by is None and not knocked_over(name, o))


def _on_object(ref: str, objs: tuple[str, ...], state: FinalState) -> bool:
    """Every one of ``objs`` rests on ``ref``, or on one of them that does (a stack is
    what "put the blocks on X" asks for)."""
    supported, left = {ref}, list(objs)
    while left:
        nxt = next((n for n in left if any(_rests_on(n, state.objects[n], s, state.objects[s])
                                           for s in supported)), None)
        if nxt is None:
            return False
        supported.add(nxt)
        left.remove(nxt)
    return not knocked_over(ref, state.objects[ref])


def state_satisfies(state: FinalState, entry: dict) -> bool:
    """Whether the final physical ``state`` satisfies one acceptable entry, as a person
    would judge it: in a bin or drawer = inside its walls on its floor; on a plate = upright
    on it; a hold place = held by an arm that serves it; "<relation> X" = there, upright
    on the table (not stacked on anything); an object X ("on X", "in X") = resting on X,
    or on one of the moved objects that does."""
    layout = station_layout(state.station)
    target, objs = entry["target"], entry_objects(entry)
    places = [q for q in layout.places if q.name == target]
    if places:
        def ok(q, n):
            o = state.objects[n]
            if q.hold:
                return _held_for(o, q, entry.get("arm"))
            if any(b.name == f"{q.container or q.name}/floor" for b in layout.fixtures):
                return _in_container(layout, q, n, o)
            return _on_surface(q, n, o)
        return all(any(ok(q, n) for q in places) for n in objs)
    for rel in RELATIONS:
        if target.startswith(rel + " ") and target[len(rel) + 1:] in state.objects:
            ref = state.objects[target[len(rel) + 1:]]
            return all(_by_relation(rel, ref, n, state.objects[n]) for n in objs)
    ref = target[3:] if target.startswith(("on ", "in ")) else target
    return _on_object(ref, objs, state)


def goal_reached(scenario: Task, actions: tuple[Action, ...], state: FinalState) -> bool:
    """Task success of carrying out ``actions``: all were done, and the final state meets
    the goal of each of their steps, each step by an entry about other objects than the
    other steps' (one item on its plate cannot stand for two sorting steps)."""
    setting = get_setting(scenario.setting)
    met = [[frozenset(entry_objects(e)) for e in setting.acceptable_at(scenario, actions[:t])
            if state_satisfies(state, e)] for t in range(len(actions))]

    def distinct(t: int, used: frozenset) -> bool:
        return t == len(met) or any(distinct(t + 1, used | objs) for objs in met[t] if not objs & used)
    return state.completed and distinct(0, frozenset())


def _judge(scenario: Task, decisions: tuple[Decision, ...], history: tuple[Action, ...],
           finished: str, station: Station, context) -> tuple[bool, bool]:
    """Plan success: every step chose an acceptable action (carried out or not). Task
    success: the episode completed every step and the final state satisfies each goal."""
    setting = get_setting(scenario.setting)
    steps = max(setting.STEPS, 1)
    chosen = tuple(d.action for d in decisions)
    plan_ok = len(chosen) == steps and all(
        is_acceptable(a, setting.acceptable_at(scenario, chosen[:t])) for t, a in enumerate(chosen))
    task_ok = len(history) == steps and goal_reached(scenario, history, snapshot(station, context, finished))
    return plan_ok, task_ok


def _record(scenario: Task, decisions: tuple[Decision, ...], history: tuple[Action, ...]) -> Record | None:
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


def run_episode(scenario: Task, *, artifact: CalibrationArtifact, mcqa: Callable, question: Callable,
                human: HumanSystem | None = None, meshcat: Meshcat | None = None,
                recording: Path | None = None, seed: int = 0) -> EpisodeResult:
    """Simulate ``scenario`` through the full Diagram; ``human`` defaults to the simulated
    person of appendix A4. With ``recording`` (needs ``meshcat``) writes a Meshcat HTML."""
    t_start = time.perf_counter()
    setting = get_setting(scenario.setting)
    if meshcat is not None:
        meshcat.Delete()
    station = build_station(station_config(scenario, seed=seed), meshcat=meshcat)
    human = human or SimulatedHuman(lambda done: setting.acceptable_at(scenario, done))
    b = DiagramBuilder()
    sd = b.AddSystem(station.diagram)
    planner = b.AddSystem(KnowNoPlanner(PlannerConfig(
        setting=scenario.setting, artifact=artifact, mcqa=mcqa, question=question,
        places=tuple(scenario.places or setting.PLACES), max_steps=max(setting.STEPS, 1), seed=seed)))
    executive = b.AddSystem(executive_for(station))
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
