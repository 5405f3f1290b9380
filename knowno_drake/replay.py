"""Replaying records without the LLM: their options as actions, the branch each follows,
and the physics of the actions a record or a method carries out.

``collect --update`` and ``evaluate`` both judge replayed actions through
:func:`judge_in_physics`: each distinct run once, in an :class:`ExecutionCache`.
"""
from __future__ import annotations

from collections.abc import Callable, Hashable

from calibration.errors import InputError
from calibration.records import Record
from planners.actions import Action
from planners.llm.grammar import parse_action
from knowno_drake.execute import ExecTask, ExecutionCache
from knowno_drake.human import acceptable_labels
from knowno_drake.judge import goal_reached
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Task


def parse_step_actions(step, task: Task) -> dict:
    """The step's options parsed in ``task`` (label -> Action or None)."""
    module = SETTINGS[task.setting]
    places = list(task.places or module.PLACES)
    return {k: None if k == step.not_listed else parse_action(v, list(task.objects), places,
                                                                task.setting)
            for k, v in step.options.items()}


def record_branch(record: Record, task: Task) -> list[tuple[dict, tuple]]:
    """Per step, its parsed actions and the actions done before it (the A4 branch the
    record follows: the best-scored true label of each earlier step). InputError when the
    record's labels are not what its task makes them."""
    module, done, out = SETTINGS[task.setting], (), []
    for t, step in enumerate(record.steps):
        if step.options is None:
            raise InputError(f"record {record.id!r} step {t} has no options to replay", field="options")
        actions = parse_step_actions(step, task)
        true = acceptable_labels(actions, step.not_listed, module.acceptable_at(task, done))
        if sorted(true) != sorted(step.true):
            raise InputError(f"record {record.id!r} step {t}: its true labels {step.true} are not "
                             f"those of its scenario ({true}); wrong scenarios file?", field="true")
        out.append((actions, done))
        best = max(step.true, key=lambda y: step.scores[y])
        done = done + ((actions[best] or _human_action(task, done)),)
    return out


def _human_action(task: Task, done: tuple):
    """What the simulated human states when "not listed" is the truth (appendix A4)."""
    return Action.from_entry(SETTINGS[task.setting].acceptable_at(task, done)[0])


def label_action(step, actions: dict, label: str, task: Task, done: tuple):
    """The action carried out for ``label``: its option's, or the human's for "not listed"."""
    if label == step.not_listed:
        return _human_action(task, done)
    return actions[label]


def station_seed(record: Record) -> int:
    """The seed of the record's station (object placement): the record's own LLM seed."""
    seed = record.meta.get("seed")
    if not isinstance(seed, int):
        raise InputError(f"record {record.id!r} has no meta.seed to replay its scenario with",
                         field="meta.seed")
    return seed


def judge_in_physics(tasks: dict[Hashable, ExecTask], cache: ExecutionCache, executor,
                     progress: Callable[[int], None] = lambda n=1: None) -> dict[Hashable, bool]:
    """Whether each task's actions reach its goal in physics, by key: the runs not yet in
    ``cache`` go to ``executor`` (each distinct one once), and every final state is judged."""
    cache.run(list(tasks.values()), executor, progress)
    return {k: goal_reached(t.task, t.actions, cache.state(t), t.seed) for k, t in tasks.items()}
