"""The ``scene`` formulation: candidates from the scene, facts in the prompt, short queries.

- **Candidates**: every action the setting's grammar allows in the scene
  (``grammar.enumerate_actions``), no word list in between, but those with an arm the
  facts say does not reach the object (``feasible_actions``). Tabletop's grammar is
  combinatorial (movers x relations x references), so it is scored in two stages: first
  which objects move (every mover the grammar allows, ``mover_query``), then every action
  of the ``movers_kept`` best movers of each group size (one, two, three objects).
- **Facts**: each object is written with what it is and, in the bimanual setting, where it
  lies (``facts``: object -> words, given by the caller from the station's object table,
  see ``knowno_drake.scene_facts``), so a 270M model need not know that RedBull is
  caffeinated or which arm reaches the can.
- **Scores**: the scene is the shared prefix (ending "You: Shall I"); each candidate adds
  " <option>?" and the next token's " Yes" / " No" give P(yes), with the temperature of
  ``prompts/scene.yaml``. The four best become the options; the label scores follow
  ``option_scores.label_scores`` (not listed: none of the four is acceptable).
"""
from __future__ import annotations

import functools
import hashlib
import math
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

import yaml

from calibration.errors import InputError
from planners.actions import ARMS, Action
from planners.llm.backends import SCENE_ADAPTER, BackendConfig
from planners.llm.backends.base import normalise
from planners.llm.grammar import enumerate_actions, render_action
from planners.llm.options import N_OPTIONS, done_objects, pad
from planners.llm.prompts import load_setting, template_sha256

if TYPE_CHECKING:
    from planners.llm.backends import LLMBackend

SCENE = "scene"
ARM_ONLY = "{arm} arm only"  # the fact that only this arm reaches an object
_PATH = Path(__file__).resolve().parent / "prompts" / "scene.yaml"
Facts = Mapping[str, Sequence[str]]


@functools.lru_cache(maxsize=None)
def scene_templates() -> dict:
    """The formulation's prompt data (``prompts/scene.yaml``)."""
    return yaml.safe_load(_PATH.read_text())


@functools.lru_cache(maxsize=None)
def scene_sha256(setting: str) -> str:
    """SHA-256 of what the formulation's prompts are made from: the setting's prompt data
    (``template_sha256``) and ``prompts/scene.yaml``."""
    return hashlib.sha256(template_sha256(setting).encode() + _PATH.read_bytes()).hexdigest()


def scene_adapter(kind: str, adapter_path: str | None) -> str | None:
    """The adapter a backend scores this formulation with: the one named, else, for the
    embedded model, the formulation's own (``SCENE_ADAPTER``), not the shipped default."""
    return str(SCENE_ADAPTER) if kind == "embedded" and adapter_path is None else adapter_path


def scene_backend(config_json: str) -> str:
    """A BackendConfig (JSON) with ``scene_adapter``'s adapter."""
    c = BackendConfig.model_validate_json(config_json)
    adapter = scene_adapter(c.kind, c.adapter_path)
    return c.model_copy(update={"adapter_path": adapter}).model_dump_json()


def check_facts(objects: Sequence[str], facts: Facts | None) -> None:
    """InputError unless ``facts`` maps objects of the scene to lists of words."""
    if facts is None:
        raise InputError("the scene formulation needs the objects' facts (object -> words)",
                         field="facts")
    for name, words in facts.items():
        if name not in objects or isinstance(words, str) or not all(
                isinstance(w, str) and w.strip() for w in words):
            raise InputError(f"facts of {name!r} must be a list of words about an object of "
                             "the scene", field="facts")


def scene_prefix(objects: Sequence[str], instruction: str, history: Sequence[str],
                 facts: Facts) -> str:
    """The decision's shared prompt: the objects with their facts, history, instruction."""
    t = scene_templates()
    named = [t["object"].format(name=o, facts=", ".join(facts[o])) if facts.get(o) else o
             for o in objects]
    done = t["history"].format(done="; ".join(history)) if history else ""
    return t["scene"].format(objects=", ".join(named), history=done,
                             instruction=instruction.strip())


def option_query(option: str) -> str:
    return scene_templates()["query"].format(option=option)


def mover_query(objects: Sequence[str]) -> str:
    names = [f"the {o}" for o in objects]
    what = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return scene_templates()["mover_query"].format(what=what)


def scene_actions(setting: str, objects: Sequence[str], places: Sequence[str],
                  history: Sequence[str] = ()) -> list[Action]:
    """Every grammar action of the scene (objects moved in ``history`` excluded)."""
    cfg = load_setting(setting)
    return enumerate_actions(setting, objects, places, done_objects(cfg, objects, places,
                                                                    history))


def feasible_actions(setting: str, objects: Sequence[str], places: Sequence[str],
                     history: Sequence[str], facts: Facts) -> list[Action]:
    """The scene's grammar actions (``scene_actions``) but those whose arm the facts say
    does not reach an object they move (``ARM_ONLY`` names the only arm that does)."""
    def reaches(a: Action) -> bool:
        return a.arm is None or not any(ARM_ONLY.format(arm=other) in facts.get(o, ())
                                        for o in a.objects for other in ARMS if other != a.arm)
    return [a for a in scene_actions(setting, objects, places, history) if reaches(a)]


def factorised(setting: str) -> bool:
    """Whether the setting is scored in two stages (which objects, then where)."""
    return bool(load_setting(setting).groupable)


def movers(actions: Sequence[Action]) -> list[tuple[str, ...]]:
    """The distinct object groups the actions move, in order."""
    return list(dict.fromkeys(a.objects for a in actions))


def p_yes(backend: LLMBackend, prefix: str, queries: Sequence[str]) -> list[float]:
    """P(yes) after ``prefix + query`` for each query, with the formulation's temperature."""
    yes, no = scene_templates()["answers"]
    temperature = float(scene_templates()["temperature"])
    out = []
    for lp in backend.parallel_label_logprobs(prefix, list(queries), [yes, no]):
        p = normalise(lp)[yes]
        logit = math.log(max(p, 1e-12)) - math.log(max(1.0 - p, 1e-12))
        out.append(1.0 / (1.0 + math.exp(-logit / temperature)))
    return out


def scored_candidates(backend: LLMBackend, setting: str, objects: Sequence[str],
                      places: Sequence[str], instruction: str, history: Sequence[str],
                      facts: Facts) -> tuple[str, dict[str, float]]:
    """The prefix and P(yes) of every scored candidate's option text."""
    prefix = scene_prefix(objects, instruction, history, facts)
    actions = feasible_actions(setting, objects, places, history, facts)
    if factorised(setting) and actions:
        groups = movers(actions)
        first = dict(zip(groups, p_yes(backend, prefix, [mover_query(g) for g in groups])))
        kept = {g for size in {len(g) for g in groups} for g in sorted(
            (g for g in groups if len(g) == size), key=first.get, reverse=True)[
                :int(scene_templates()["movers_kept"])]}
        actions = [a for a in actions if a.objects in kept]
    texts = list(dict.fromkeys(render_action(a, setting) for a in actions))
    return prefix, dict(zip(texts, p_yes(backend, prefix, [option_query(t) for t in texts])))


def scene_options(backend: LLMBackend, setting: str, objects: Sequence[str],
                  places: Sequence[str], instruction: str, history: Sequence[str],
                  facts: Facts) -> tuple[list[str], dict[str, float], str]:
    """The four options (padded), the P(yes) of every scored text and the prompt text."""
    prefix, p = scored_candidates(backend, setting, objects, places, instruction, history,
                                  facts)
    texts = pad(sorted(p, key=p.get, reverse=True)[:N_OPTIONS])
    missing = [t for t in texts if t not in p]  # the padding, scored as deployment shows it
    p.update(zip(missing, p_yes(backend, prefix, [option_query(t) for t in missing])))
    prompt = "\n\n".join(prefix + option_query(t) for t in dict.fromkeys(texts))
    return texts, p, prompt
