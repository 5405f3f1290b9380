"""Humans as diagram systems: they read ``help_query`` and answer on ``human_response``.

- :class:`SimulatedHuman` knows the scenario's acceptable outcomes and follows appendix A4:
  it picks the highest-ranked acceptable option of the set, supplies the right action when
  "an option not listed here" is in the set and really is the case, and halts otherwise.
- :class:`ConsoleHuman` asks whoever sits at the terminal; what a person types there or on
  the help page is read by one rule, :func:`read_typed_action`.
- :class:`knowno_drake.meshcat_human.MeshcatHuman` asks in the browser, beside the scene.
- :class:`ScriptedHuman` replays fixed answers (tests).
"""
from __future__ import annotations

import time
from typing import Callable, Iterable, Sequence

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from planners.actions import Action, Observation
from planners.llm.grammar import parse_action
from knowno_drake.planner_system import HelpQuery, HumanResponse

TYPED_MAX = 200  # characters of a typed action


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
                return HumanResponse(query.id, label=label, action=Action.from_entry(acceptable[0]))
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


def read_typed_action(text: str, query: HelpQuery, *, setting: str, objects: tuple[str, ...],
                      places: tuple[str, ...]) -> tuple[HumanResponse | None, str]:
    """The answer ``text`` gives to ``query``, or (None, why it is refused).

    The text must be one action of the setting's grammar naming objects and places of this
    scene; an action that is one of the options answers with that option's label.
    """
    text = text.strip()
    if not text:
        return None, "Type an action first, e.g. 'put the ... in the ...'."
    if len(text) > TYPED_MAX or not text.isprintable():
        return None, f"Refused: type one line of at most {TYPED_MAX} characters."
    action = parse_action(text, objects, places, setting)
    if action is None:
        where = f"one place ({', '.join(places)})" if places else "where it goes by another object"
        return None, (f"Refused: {text[:60]!r} is not an action in this scene. Name one of the "
                      f"objects ({', '.join(objects)}) and {where}.")
    label = next((k for k, a in query.actions if a == action), None)
    if label is not None:
        return HumanResponse(query.id, label=label), ""
    return HumanResponse(query.id, label=query.not_listed, action=action), ""


class ConsoleHuman(HumanSystem):
    """Asks at the terminal (``--interactive console``): a label picks an option, q or an
    empty line halts, anything else is read as an action by :func:`read_typed_action` in
    the scene the ``observation`` input shows. ``read``/``write`` default to input/print."""

    def __init__(self, *, setting: str, places: tuple[str, ...], read: Callable[[str], str] = input,
                 write: Callable[[str], None] = print, **kw):
        super().__init__(**kw)
        self._setting, self._places = setting, tuple(places)
        self._read, self._write = read, write
        self._observation = self.DeclareAbstractInputPort("observation", AbstractValue.Make(Observation(objects=())))

    def respond(self, context, query: HelpQuery) -> HumanResponse:
        objects = self._observation.Eval(context).object_names
        options = dict(query.options)
        self._write(f"\nThe robot asks: {query.question}")
        for label in query.ranked:
            self._write(f"  {label}) {options[label]}")
        while True:
            text = self._read("Your answer (a label, an action in your words, or q to stop): ").strip()
            if text.lower() in ("", "q", "quit", "none"):
                return HumanResponse(query.id, halt=True)
            if text.upper() in options:
                return HumanResponse(query.id, label=text.upper())
            resp, why = read_typed_action(text, query, setting=self._setting, objects=objects, places=self._places)
            if resp is not None:
                return resp
            self._write(f"  {why}")
