"""Training examples for per-option scoring, made by the project's own samplers.

One *decision* is a scene (objects, instruction, history) and its candidate actions, each
with target 1 when it is acceptable there and 0 otherwise; a decision with no acceptable
candidate teaches every P(yes) down, which is what makes "not listed" win (see
``planners.llm.option_scores``). Candidates come from ``candidate_actions``, the rule the
deployed planner uses, and prompts from ``option_prompt``. Multi-step decisions are taken
at a random step of a random acceptable branch, so they carry their history. Scenarios with
a held-out phrasing or template (``scenarios.phrasings``) are never used.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np

from knowno_drake.human import is_acceptable
from knowno_drake.scenarios import SETTINGS, sample
from knowno_drake.scenarios.phrasings import heldout
from knowno_drake.scenarios.seeds import check_seed
from planners.actions import Action
from planners.llm.grammar import parse_action, render_action
from planners.llm.option_scores import option_prompt
from planners.llm.options import N_OPTIONS, candidate_actions
from planners.llm.prompting import scene_text
from planners.llm.prompts import load_setting, templates


@dataclass(frozen=True)
class Decision:
    """A scene's shared prompt prefix and its candidates' prompt suffixes with targets."""

    setting: str
    scenario_id: str
    scene: str
    queries: tuple[str, ...]
    targets: tuple[int, ...]


def decisions_for(scenario, rng: np.random.Generator) -> Decision:
    """The decision at a random step of ``scenario`` (step 0 for single-step settings)."""
    module, cfg = SETTINGS[scenario.setting], load_setting(scenario.setting)
    objects, places = list(scenario.objects), list(scenario.places or module.PLACES)
    done: tuple = ()
    for _ in range(int(rng.integers(module.STEPS))):
        acceptable = module.acceptable_at(scenario, done)
        if not acceptable:
            break
        done = done + (Action.from_entry(acceptable[int(rng.integers(len(acceptable)))]),)
    history = [render_action(a, cfg.name) for a in done]
    acceptable = module.acceptable_at(scenario, done)
    candidates = candidate_actions(cfg, scenario.instruction, objects, places, history)
    if len(candidates) < N_OPTIONS:  # deployment pads with "do nothing" and scores it
        candidates.append(templates()["pad_option"])
    scene = scene_text(cfg, objects, scenario.instruction, history)
    targets = [int(is_acceptable(parse_action(t, objects, places, cfg.name), acceptable))
               for t in candidates]
    return Decision(scenario.setting, scenario.id, scene,
                    tuple(option_prompt(scene, t).query for t in candidates), tuple(targets))


def make_decisions(settings: list[str], n_per_setting: int, seed: int) -> list[Decision]:
    """``n_per_setting`` trainable decisions per setting from sampler seed ``seed`` (a
    training seed), interleaved across settings; held-out phrasings are skipped."""
    check_seed(seed, training=True)
    rng = np.random.default_rng(seed)
    per_setting = []
    for setting in settings:
        kept, drawn = [], 0
        while len(kept) < n_per_setting:
            batch = sample(setting, drawn + 2 * n_per_setting, seed)[drawn:]
            drawn += len(batch)
            kept += [s for s in batch if not heldout(s.meta["phrasing"])]
        per_setting.append([decisions_for(s, rng) for s in kept[:n_per_setting]])
    return [d for group in zip(*per_setting) for d in group]


def data_sha256(decisions: list[Decision]) -> str:
    """SHA-256 of the decisions as JSON lines: names the training data in the adapter card."""
    digest = hashlib.sha256()
    for d in decisions:
        digest.update((json.dumps(asdict(d), sort_keys=True) + "\n").encode())
    return digest.hexdigest()
