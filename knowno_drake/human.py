"""Humans as diagram systems: they read ``help_query`` and answer on ``human_response``.

- :class:`SimulatedHuman` knows the scenario's acceptable outcomes and follows appendix A4:
  it picks the highest-ranked acceptable option of the set, supplies the right action when
  "an option not listed here" is in the set and really is the case, and halts otherwise.
- :class:`ConsoleHuman` asks whoever sits at the terminal.
- :class:`knowno_drake.meshcat_human.MeshcatHuman` asks in the browser, beside the scene.
- :class:`ScriptedHuman` replays fixed answers (tests).
"""
from __future__ import annotations

import time
from typing import Callable, Iterable, Sequence

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from planners.actions import Action
from knowno_drake.planner_system import HelpQuery, HumanResponse


def entry_action(entry: dict) -> Action:
    """The action an ``acceptable`` entry of a scenario file describes."""
    objs = entry["object"]
    return Action(objects=(objs,) if isinstance(objs, str) else tuple(objs),
                  target=entry["target"], arm=entry.get("arm"))


def is_acceptable(action: Action | None, acceptable: Sequence[dict]) -> bool:
    return action is not None and any(action.matches(e) for e in acceptable)


def acceptable_labels(actions: dict[str, Action | None], not_listed: str | None,
                      acceptable: Sequence[dict]) -> list[str]:
    """The option labels that are acceptable; "not listed" when none of the others is."""
    labels = [lab for lab, a in actions.items() if lab != not_listed and is_acceptable(a, acceptable)]
    return labels or ([not_listed] if not_listed else [])


def simulated_choice(query: HelpQuery, acceptable: Sequence[dict]) -> HumanResponse:
    """Appendix A4's human: the highest-ranked acceptable label of the set, else halt."""
    actions = dict(query.actions)
    true = acceptable_labels(actions, query.not_listed, acceptable)
    for label in query.ranked:
        if label in true:
            if label == query.not_listed:
                return HumanResponse(query.id, label=label, action=entry_action(acceptable[0]))
            return HumanResponse(query.id, label=label)
    return HumanResponse(query.id, halt=True)


class HumanSystem(LeafSystem):
    """Answers each new help query once (periodic unrestricted update); subclasses decide how."""

    def __init__(self, period_s: float = 0.05):
        super().__init__()
        self._query = self.DeclareAbstractInputPort("help_query", AbstractValue.Make(None))
        self._state = self.DeclareAbstractState(AbstractValue.Make(None))
        self.DeclareAbstractOutputPort(
            "human_response", lambda: AbstractValue.Make(None),
            lambda c, out: out.set_value(c.get_abstract_state(self._state).get_value()),
            prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        self.answers: list[tuple[HelpQuery, HumanResponse]] = []
        self.wait_s = 0.0  # wall time spent answering (a person's thinking, not simulation)

    def answer(self, query: HelpQuery) -> HumanResponse:
        raise NotImplementedError

    def respond(self, context, query: HelpQuery) -> HumanResponse:
        """The answer to ``query``; humans that look at the scene override this to read
        their other inputs from ``context``."""
        return self.answer(query)

    def _update(self, context, state) -> EventStatus:
        query: HelpQuery | None = self._query.Eval(context)
        last: HumanResponse | None = context.get_abstract_state(self._state).get_value()
        if query is not None and (last is None or last.query_id != query.id):
            t0 = time.perf_counter()
            resp = self.respond(context, query)
            self.wait_s += time.perf_counter() - t0
            self.answers.append((query, resp))
            state.get_mutable_abstract_state(self._state).set_value(resp)
        return EventStatus.Succeeded()


class SimulatedHuman(HumanSystem):
    """Knows the acceptable outcomes: ``acceptable_at(done_actions)`` -> the entries for the
    next step (a scenario setting's ``acceptable_at`` bound to its scenario)."""

    def __init__(self, acceptable_at: Callable[[tuple[Action, ...]], Sequence[dict]], **kw):
        super().__init__(**kw)
        self._acceptable_at = acceptable_at

    def answer(self, query: HelpQuery) -> HumanResponse:
        return simulated_choice(query, self._acceptable_at(query.history))


class ScriptedHuman(HumanSystem):
    """Replays ``script`` in order: a label, an :class:`Action` (unlisted), or None (halt)."""

    def __init__(self, script: Iterable[str | Action | None], **kw):
        super().__init__(**kw)
        self._script = list(script)

    def answer(self, query: HelpQuery) -> HumanResponse:
        item = self._script.pop(0) if self._script else None
        if isinstance(item, Action):
            return HumanResponse(query.id, label=query.not_listed, action=item)
        return HumanResponse(query.id, label=item) if item else HumanResponse(query.id, halt=True)


def parse_console_answer(text: str, query: HelpQuery) -> HumanResponse | None:
    """``A`` picks a label; ``object -> target`` gives an unlisted action; empty or ``q`` halts.

    Returns None when the text is none of these (ask again).
    """
    text = text.strip()
    if text.lower() in ("", "q", "quit", "none"):
        return HumanResponse(query.id, halt=True)
    if "->" in text:
        obj, _, target = (p.strip() for p in text.partition("->"))
        if obj and target:
            return HumanResponse(query.id, label=query.not_listed, action=Action((obj,), target))
        return None
    label = text.upper() if text.upper() in dict(query.options) else text
    return HumanResponse(query.id, label=label) if label in dict(query.options) else None


class ConsoleHuman(HumanSystem):
    """Asks at the terminal (``--interactive``); ``read``/``write`` default to input/print."""

    def __init__(self, read: Callable[[str], str] = input, write: Callable[[str], None] = print, **kw):
        super().__init__(**kw)
        self._read, self._write = read, write

    def answer(self, query: HelpQuery) -> HumanResponse:
        options = dict(query.options)
        self._write(f"\nThe robot asks: {query.question}")
        for label in query.ranked:
            self._write(f"  {label}) {options[label]}")
        while True:
            resp = parse_console_answer(self._read(
                "Your answer (a label, 'object -> target' for another action, or q to stop): "), query)
            if resp is not None:
                return resp
            self._write("  not understood; type one of the labels above")
