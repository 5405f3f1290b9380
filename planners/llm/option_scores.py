"""Per-option scoring: the probability that one candidate action does what was asked.

Each candidate gets its own short prompt (the scene, then "You: I will <option>. We:
Right? You:", ``option_query`` in templates.yaml) and is scored by the next token,
P(" Yes") normalised over " Yes" and " No". The scene is the prompt's shared prefix, so a backend that caches
prefixes evaluates it once per decision. A decision's label scores are then

    f(option) ∝ P(yes | option),   f(not listed) ∝ prod over the listed options of (1 - P(yes)),

i.e. the chance that none of the listed options is acceptable, all normalised to sum to 1.
Fine-tuning (``knowno_drake.finetune``) trains on exactly these prompts, so the adapter and
the deployed planner see the same text. Why options and not letters: a 270M model binds
answer letters to options poorly (its letter scores follow the label's position).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Mapping, Sequence

from planners.llm.backends.base import normalise
from planners.llm.prompting import Prompt
from planners.llm.prompts import templates

if TYPE_CHECKING:
    from planners.llm.backends import LLMBackend


def option_prompt(scene: str, option: str) -> Prompt:
    """The yes/no prompt for one candidate; ``prefix`` is the scene, shared by its candidates."""
    return Prompt(prefix=scene, query=templates()["option_query"].format(option=option))


def answers() -> tuple[str, str]:
    """The answer words (yes, no); each is one token after a space."""
    yes, no = templates()["option_answers"]
    return yes, no


def yes_probabilities(backend: LLMBackend, scene: str,
                      options: Sequence[str]) -> dict[str, float]:
    """P(yes) of each option text for this scene (yes/no normalised, one LLM call each)."""
    yes, no = answers()
    options = list(dict.fromkeys(options))
    queries = [option_prompt(scene, o).query for o in options]
    logps = backend.suffix_label_logprobs(scene, queries, [yes, no])
    return {o: normalise(lp)[yes] for o, lp in zip(options, logps)}


def label_scores(p_yes: Mapping[str, float], not_listed: str) -> dict[str, float]:
    """Label scores from each listed label's P(yes); ``not_listed`` gets P(none acceptable).

    ``p_yes`` maps every label but ``not_listed`` to its option's P(yes)."""
    weights = {**p_yes, not_listed: math.prod(1.0 - p for p in p_yes.values())}
    total = sum(weights.values())  # > 0: the not-listed weight is 1 when every P(yes) is 0
    return {k: w / total for k, w in weights.items()}
