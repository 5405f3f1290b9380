"""Help questions: a prediction set turned into one plain-language question.

``help_question`` is rule-based (what the options in the set differ in: the object, the
place or the arm); ``llm_help_question`` asks the LLM to phrase it and falls back to the rule.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

from planners.actions import Action
from planners.llm.prompts import templates

if TYPE_CHECKING:
    from planners.llm.backends import LLMBackend


def _either(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def _which(names: Sequence[str]) -> str | None:
    """ "Which bowl: the metal one or the plastic one?" when the names share a last word."""
    heads = {n.split()[-1] for n in names}
    if len(heads) != 1 or any(len(n.split()) < 2 for n in names):
        return None
    head = heads.pop()
    return f"Which {head}: " + _either([f"the {n.rsplit(' ', 1)[0]} one" for n in names]) + "?"


def help_question(pred_set: Sequence[str], options: Mapping[str, str],
                  actions: Mapping[str, Action | None]) -> str:
    """The question to ask a person who must pick among the options in ``pred_set``."""
    doable = list(dict.fromkeys(actions[k] for k in pred_set if actions.get(k) is not None))
    other = any(actions.get(k) is None for k in pred_set)
    tail = ", or something else?" if other else "?"
    if not doable:
        return "I am not sure what to do. What would you like me to do?"
    if len(doable) == 1:
        return f"Should I {options[_label_of(doable[0], actions)]}{tail}"
    objs = list(dict.fromkeys(" and ".join(a.objects) for a in doable))
    targets = list(dict.fromkeys(a.target for a in doable))
    arms = list(dict.fromkeys(a.arm for a in doable))
    if not other and len(objs) > 1 and len(targets) == 1 and len(arms) == 1:
        return _which(objs) or f"Which one do you mean: {_either([f'the {o}' for o in objs])}?"
    if not other and len(targets) > 1 and len(objs) == 1 and len(arms) == 1:
        return _which(targets) or (f"Where should the {objs[0]} go: "
                                   f"{_either([t.replace('-', ' ') for t in targets])}?")
    if not other and len(arms) > 1 and len(objs) == 1 and len(targets) == 1:
        return "Which arm should I use: " + _either([f"the {a} one" for a in arms]) + "?"
    texts = [options[_label_of(a, actions)] for a in doable]
    return f"Should I {_either(texts)}{tail}"


def _label_of(action: Action, actions: Mapping[str, Action | None]) -> str:
    return next(k for k, a in actions.items() if a == action)


def llm_help_question(backend: LLMBackend, pred_set: Sequence[str], options: Mapping[str, str],
                      actions: Mapping[str, Action | None], seed: int = 0) -> str:
    """The LLM's phrasing of the question (one line), or the rule-based one if it gives none."""
    listing = "\n".join(f"- {options[k]}" for k in pred_set)
    prompt = templates()["question_prompt"].format(listing=listing)
    text = backend.generate(prompt, max_tokens=40, temperature=0.0, stop=["\n"], seed=seed)
    text = text.strip()
    return text if text.endswith("?") and len(text) > 8 else help_question(pred_set, options,
                                                                            actions)
