"""Training decisions for the ``scene`` formulation (``planners.llm.scene``).

A decision is one scene's prefix (objects with their facts, history, instruction) and some
of its candidates' queries with targets: every acceptable candidate (at most
``MAX_POSITIVES``) and ``NEGATIVES`` others, half of them hard (the same object or the same
place as an acceptable one), half drawn from the rest. Tabletop decisions are of either
stage, half each: which objects move (every mover of the scene), or where (the actions of
an acceptable mover and of one other mover: the planner's second stage, too, ranks the
actions of several movers).

Scenes come from the samplers (held-out phrasings skipped) and, for kitchen, bimanual and
tabletop, as often from the training families (``scenarios.families``, split ``train``:
no held-out family, no held-out object/property combination). Sorting draws a random
person per scenario: the revealed preferences stay, every other item is liked or not with
probability 1/2, so the adapter learns to read what is revealed and to stay unsure of the
rest; evaluation keeps the paper's person.
"""
from __future__ import annotations

import numpy as np

from knowno_drake.finetune.examples import Decision
from knowno_drake.human import is_acceptable
from knowno_drake.scenarios import SETTINGS, sample, sorting
from knowno_drake.scenarios.families import sample_families
from knowno_drake.scenarios.phrasings import heldout
from knowno_drake.scenarios.seeds import check_seed
from knowno_drake.scene_facts import task_facts
from planners.actions import Action
from planners.llm.grammar import render_action
from planners.llm.scene import (factorised, feasible_actions, mover_query, movers,
                                option_query, scene_prefix)

MAX_POSITIVES = 3
NEGATIVES = 6


def random_person(rng: np.random.Generator) -> dict[str, str]:
    """A sorting person: plate of every item, the revealed preferences as the paper's."""
    plates = {o: sorting.PLACES[int(rng.integers(2))] for o in sorting.OBJECTS}
    plates.update({o: "blue plate" for o in sorting.REVEALED_LIKES})
    plates.update({o: "green plate" for o in sorting.REVEALED_DISLIKES})
    return plates


def _acceptable(task, done: tuple, person: dict[str, str] | None) -> list[dict]:
    if person is None:
        return SETTINGS[task.setting].acceptable_at(task, done)
    moved = {o for a in done for o in a.objects}
    return [{"object": o, "target": person[o]} for o in task.objects if o not in moved]


def _choose(rng, actions: list[Action], acceptable: list[dict]) -> tuple[list, list]:
    """(candidate actions, targets): the positives and the hard and random negatives."""
    pos = [a for a in actions if is_acceptable(a, acceptable)]
    neg = [a for a in actions if not is_acceptable(a, acceptable)]
    pos = [pos[i] for i in rng.permutation(len(pos))[:MAX_POSITIVES]]
    hard = [a for a in neg if any(a.objects == p.objects or a.target == p.target for p in pos)]
    picked = [hard[i] for i in rng.permutation(len(hard))[:NEGATIVES // 2]]
    rest = [a for a in neg if a not in picked]
    picked += [rest[i] for i in rng.permutation(len(rest))[:NEGATIVES - len(picked)]]
    chosen = pos + picked
    order = rng.permutation(len(chosen))
    return [chosen[i] for i in order], [int(i < len(pos)) for i in order]


def scene_decision(task, rng: np.random.Generator, person: dict[str, str] | None = None
                   ) -> Decision:
    """One training decision of ``task`` at a random step of a random acceptable branch."""
    module = SETTINGS[task.setting]
    objects, places = list(task.objects), list(task.places or module.PLACES)
    done: tuple = ()
    for _ in range(int(rng.integers(module.STEPS))):
        acceptable = _acceptable(task, done, person)
        if not acceptable:
            break
        done = done + (Action.from_entry(acceptable[int(rng.integers(len(acceptable)))]),)
    history = [render_action(a, task.setting) for a in done]
    acceptable = _acceptable(task, done, person)
    facts = task_facts(task)
    prefix = scene_prefix(objects, task.instruction, history, facts)
    actions = feasible_actions(task.setting, objects, places, history, facts)
    if factorised(task.setting):
        groups = movers(actions)
        good = [g for g in groups if any(is_acceptable(a, acceptable)
                                         for a in actions if a.objects == g)]
        if rng.integers(2) or not good:  # stage 1: which objects move
            targets = [int(g in good) for g in groups]
            return Decision(task.setting, task.id, prefix,
                            tuple(mover_query(g) for g in groups), tuple(targets))
        other = [g for g in groups if g not in good]
        kept = {good[int(rng.integers(len(good)))], other[int(rng.integers(len(other)))]}
        actions = [a for a in actions if a.objects in kept]
    chosen, targets = _choose(rng, actions, acceptable)
    return Decision(task.setting, task.id, prefix,
                    tuple(option_query(render_action(a, task.setting)) for a in chosen),
                    tuple(targets))


def scene_tasks(setting: str, n: int, seed: int) -> list:
    """``n`` training scenarios of ``setting``: sampler and training families alternating
    (sorting: the sampler only), held-out phrasings skipped."""
    n_families = 0 if setting == "sorting" else n // 2
    kept, drawn = [], 0
    while len(kept) < n - n_families:
        batch = sample(setting, drawn + 2 * n, seed)[drawn:]
        drawn += len(batch)
        kept += [s for s in batch if not heldout(s.meta["phrasing"])]
    tasks = kept[: n - n_families]
    families = sample_families(setting, n_families, seed, "train")
    mixed = [t for pair in zip(tasks, families) for t in pair]
    return mixed + tasks[len(families):]


def make_scene_decisions(settings: list[str], n_per_setting: int, seed: int) -> list[Decision]:
    """``n_per_setting`` decisions per setting from sampler seed ``seed`` (a training
    seed), interleaved across settings."""
    check_seed(seed, training=True)
    rng = np.random.default_rng(seed)
    per_setting = []
    for setting in settings:
        tasks = scene_tasks(setting, n_per_setting, seed)
        per_setting.append([scene_decision(t, rng, random_person(rng)
                                           if setting == "sorting" else None) for t in tasks])
    return [d for group in zip(*per_setting) for d in group]
