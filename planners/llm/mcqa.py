"""KnowNo's planning as multiple-choice Q&A (paper section 2, A7) and the baselines' LLM side.

``run_mcqa`` turns a scene + instruction into four options plus "an option not listed here"
(shuffled with the seed), parses each option into an :class:`Action`, and scores the labels
by the next-token probabilities after the MCQA prompt. ``baselines`` names the baselines'
fields to compute as well: Ensemble Set frequencies, Prompt Set, Binary, RawProb, Perplexity.
``decision_baselines`` computes them for a decision already scored (a record's step).
"""
from __future__ import annotations

import functools
import hashlib
import random
import re
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Mapping, Sequence

import yaml

from calibration.errors import InputError
from calibration.records import BASELINE_FIELDS
from planners.actions import Action
from planners.llm.backends import LLMBackend, normalise
from planners.llm.grammar import parse_action
from planners.llm.option_scores import answers, label_scores, option_prompt, yes_probabilities
from planners.llm.options import (N_OPTIONS, candidate_actions, generate_options,
                                  grounded_options, pad)
from planners.llm.prompting import LABELS, build_prompt, scene_text, shuffle_options
from planners.llm.prompts import SettingConfig, load_setting, template_sha256, templates
from planners.llm.questions import help_question
from planners.llm.scene import SCENE, Facts, check_facts, scene_options, scene_sha256

_BASELINE_PROMPTS = Path(__file__).resolve().parent / "prompts" / "baselines.yaml"
ENSEMBLE_SIZE = 20
# The Ensemble Set's 20 prompts are drawn once with this seed, so their few-shot prefixes are
# the same for every scenario and are evaluated only once (cached).
ENSEMBLE_SEED = 0
OptionsMode = Literal["generate", "grounded"]
# How options are scored: ``options`` asks P(yes) of each option on its own (the default,
# see planners.llm.option_scores); ``letters`` is the paper's MCQA (next-token label
# probabilities); ``letters-cyclic`` averages each option's letter probability over the 5
# cyclic label assignments (label-position debiasing, 5 prompts); ``scene`` scores every
# grammar action with the objects' facts in the prompt (planners.llm.scene, its own adapter).
FORMULATIONS = ("options", "letters", "letters-cyclic", SCENE)
Formulation = Literal["options", "letters", "letters-cyclic", "scene"]
# The baselines with their own LLM calls; rawprob and perplexity share theirs.
BASELINES = ("ensemble", "prompt", "binary", "rawprob", "perplexity")


def check_baselines(names: Collection[str]) -> None:
    """InputError naming any of ``names`` that is not in BASELINES."""
    unknown = [n for n in names if n not in BASELINES]
    if unknown:
        raise InputError(f"unknown baseline(s) {unknown}; choose 'all', 'none' or from "
                         f"{', '.join(BASELINES)}", field="baselines")


def baseline_field(name: str) -> str:
    """The record step field (calibration.records.BASELINE_FIELDS) baseline ``name`` fills."""
    return "prompt_set" if name == "prompt" else name


def parse_baselines(text: str) -> tuple[str, ...]:
    """``"all"``, ``"none"`` or a comma list of BASELINES, as a tuple of names."""
    if text.strip() in ("all", "none"):
        return BASELINES if text.strip() == "all" else ()
    names = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    check_baselines(names or [text])
    return names


class _SharedSentenceScores:
    """The backend, with each (prompt, text) continuation scored once per decision: RawProb,
    Perplexity and Binary's most likely action read the same numbers."""

    def __init__(self, backend: LLMBackend):
        self._backend = backend
        self.continuation_logprob = functools.lru_cache(maxsize=None)(
            lambda prompt, text: tuple(backend.continuation_logprob(prompt, text)))

    def __getattr__(self, name):
        return getattr(self._backend, name)


@dataclass(frozen=True)
class MCQAResult:
    """One decision: the options, their parsed actions, the label scores (and baselines)."""

    setting: str
    prompt: str
    prompt_sha256: str
    options: dict[str, str]
    actions: dict[str, Action | None]
    not_listed: str
    scores: dict[str, float]
    options_mode: str
    formulation: str = "letters"
    ensemble: dict[str, float] | None = None
    rawprob: dict[str, float] | None = None
    perplexity: dict[str, float] | None = None
    prompt_set: list[str] | None = None
    binary: dict | None = None
    backend: dict = field(default_factory=dict)

    def to_step(self, true_labels: Sequence[str]) -> dict:
        """This decision as a calibration record step (docs/design.md / calibration.records)."""
        true = list(dict.fromkeys(true_labels))
        if not true or any(t not in self.options for t in true):
            raise InputError(f"true labels {list(true_labels)} must be a non-empty subset of "
                             f"{list(self.options)}", field="true")
        step = {"scores": dict(self.scores), "true": true, "options": dict(self.options),
                "not_listed": self.not_listed}
        for name in BASELINE_FIELDS:
            if getattr(self, name) is not None:
                step[name] = getattr(self, name)
        return step

    def true_labels(self, acceptable: Sequence[dict]) -> list[str]:
        """Labels whose action satisfies one of a scenario's ``acceptable`` entries."""
        return [k for k, a in self.actions.items()
                if a is not None and any(a.matches(entry) for entry in acceptable)]

    @property
    def provenance(self) -> dict:
        """What made these scores (see :func:`provenance`)."""
        return provenance(self.backend, self.setting, self.options_mode, self.formulation)

    def question(self, pred_set: Sequence[str]) -> str:
        """Plain-language help question for a prediction set of these options."""
        return help_question(pred_set, self.options, self.actions)


def provenance(backend: dict, setting: str, options_mode: str, formulation: str) -> dict:
    """What makes a setting's scores: the model and adapter (``backend.describe()``), the
    prompt templates, the options mode and the formulation. Records carry it; artifacts
    and backends are checked against it."""
    prompts = scene_sha256(setting) if formulation == SCENE else template_sha256(setting)
    return {"model": backend.get("model_sha256") or f"{backend.get('backend')}:{backend.get('model')}",
            "adapter": backend.get("adapter_sha256"), "prompt_template": prompts,
            "options_mode": options_mode, "formulation": formulation}


@functools.lru_cache(maxsize=None)
def baseline_prompts() -> dict:
    """The baselines' own prompt data (``prompts/baselines.yaml``), checked: its first
    Ensemble prompt is the planner's own (templates.yaml ``option_query``)."""
    data = yaml.safe_load(_BASELINE_PROMPTS.read_text())
    own = data["statement"] + data["questions"][0]
    if own != templates()["option_query"] or len(data["questions"]) != ENSEMBLE_SIZE:
        raise InputError(f"needs {ENSEMBLE_SIZE} questions, the first giving the planner's own "
                         "prompt (templates.yaml option_query)", path=str(_BASELINE_PROMPTS),
                         field="questions")
    return data


def baseline_provenance(backend: dict, setting: str, options_mode: str, formulation: str) -> dict:
    """What makes a setting's baseline fields: :func:`provenance`, with the prompt data's
    hash covering ``prompts/baselines.yaml`` too."""
    out = provenance(backend, setting, options_mode, formulation)
    digest = hashlib.sha256(out["prompt_template"].encode() + _BASELINE_PROMPTS.read_bytes())
    return {**out, "prompt_template": digest.hexdigest()}


def _check_inputs(objects: Sequence[str], instruction: str, options_mode: str,
                  formulation: str) -> None:
    if isinstance(objects, str) or not objects or not all(
            isinstance(o, str) and o.strip() for o in objects):
        raise InputError("objects must be a non-empty list of names", field="objects")
    if not isinstance(instruction, str) or not instruction.strip():
        raise InputError("instruction must be non-empty text", field="instruction")
    if options_mode not in ("generate", "grounded"):
        raise InputError(f"options_mode must be 'generate' or 'grounded', got {options_mode!r}",
                         field="options_mode")
    if formulation not in FORMULATIONS:
        raise InputError(f"formulation must be one of {', '.join(FORMULATIONS)}, got "
                         f"{formulation!r}", field="formulation")


def run_mcqa(backend: LLMBackend, *, setting: str, objects: Sequence[str], instruction: str,
             places: Sequence[str] | None = None, history: Sequence[str] = (), seed: int = 0,
             options_mode: OptionsMode = "grounded", formulation: Formulation = "options",
             baselines: Collection[str] = (), ensemble_size: int = ENSEMBLE_SIZE,
             facts: Facts | None = None) -> MCQAResult:
    """Options, parsed actions and label scores for one decision (paper fig. A2/A3), with
    the fields of the ``baselines`` named (see BASELINES). ``facts`` (object -> words)
    are the scene formulation's knowledge of the objects, required by it alone."""
    _check_inputs(objects, instruction, options_mode, formulation)
    if formulation == SCENE:
        check_facts(objects, facts)
    check_baselines(baselines)
    _check_baseline_formulation(baselines, options_mode, formulation)
    backend = _SharedSentenceScores(backend)
    cfg = load_setting(setting)
    objects, places = list(objects), list(cfg.places if places is None else places)
    scene = scene_text(cfg, objects, instruction, history)
    p_yes: dict[str, float] = {}
    if formulation == SCENE:
        texts, p_yes, scene_prompt = scene_options(backend, setting, objects, places,
                                                   instruction, history, facts)
    elif options_mode == "generate":
        texts = generate_options(backend, cfg, scene, seed)
    elif formulation == "options":  # the model's own ranking of the grammar's candidates
        p_yes = yes_probabilities(backend, scene, candidate_actions(
            cfg, instruction, objects, places, history))
        texts = pad(sorted(p_yes, key=p_yes.get, reverse=True)[:N_OPTIONS])
    else:
        texts = grounded_options(backend, cfg, scene, instruction, objects, places, history)
    options, not_listed = shuffle_options(texts, seed)
    actions = {k: None if k == not_listed else parse_action(v, objects, places, setting)
               for k, v in options.items()}
    # The baselines first: their sentence prompt continues the grounded options' KV cache.
    extra = _baselines(backend, cfg, scene, options, actions, not_listed, set(baselines),
                       ensemble_size, formulation)
    if formulation == SCENE:
        scores = label_scores({k: p_yes[v] for k, v in options.items() if k != not_listed},
                              not_listed)
    elif formulation == "options":
        listed = [v for k, v in options.items() if k != not_listed]
        p_yes.update(yes_probabilities(backend, scene, [t for t in listed if t not in p_yes]))
        scores = label_scores({k: p_yes[v] for k, v in options.items() if k != not_listed},
                              not_listed)
    else:
        scores = _letter_scores(backend, cfg, scene, options, cyclic=formulation != "letters")
    prompt = (scene_prompt if formulation == SCENE
              else scored_prompt(cfg, formulation, scene, options, not_listed))
    return MCQAResult(setting=setting, prompt=prompt,
                      prompt_sha256=hashlib.sha256(prompt.encode()).hexdigest(),
                      options=options, actions=actions, not_listed=not_listed,
                      scores={k: scores[k] for k in options}, options_mode=options_mode,
                      formulation=formulation, backend=backend.describe(), **extra)


def scored_prompt(cfg: SettingConfig, formulation: str, scene: str, options: Mapping[str, str],
                  not_listed: str) -> str:
    """The text whose sha256 a decision records (``prompt_sha256``), for the ``options`` and
    ``letters`` formulations: each listed option's yes/no prompt, or the MCQA prompt."""
    if formulation == "options":
        return "\n\n".join(option_prompt(scene, t).text
                            for k, t in options.items() if k != not_listed)
    return build_prompt(cfg, "mcqa", scene, options=dict(options)).text


def _check_baseline_formulation(baselines: Collection[str], options_mode: str,
                                formulation: str) -> None:
    """RawProb / Perplexity score the options by their sentences: not when those sentences'
    mean log-prob chose the options (letters, grounded), as the paper scores options made
    another way. The Ensemble Set varies the prompt of the options or letters formulation."""
    sentence = {"rawprob", "perplexity"} & set(baselines)
    if sentence and formulation.startswith("letters") and options_mode == "grounded":
        raise InputError(f"{', '.join(sorted(sentence))}: with grounded options the letters "
                         "formulations choose the options by these sentence scores; use "
                         "--formulation options or --options-mode generate", field="baselines")
    if "ensemble" in baselines and formulation == SCENE:
        raise InputError("the Ensemble Set is defined for the options and letters "
                         "formulations, not scene", field="baselines")


def scored_scene(*, setting: str, objects: Sequence[str], instruction: str,
                 history: Sequence[str], options: Mapping[str, str], not_listed: str,
                 options_mode: str, formulation: str, prompt_sha256: str,
                 baselines: Collection[str]) -> str:
    """The scene text of a decision already scored (a record's step), for its ``baselines``;
    InputError unless the scene rebuilt from these inputs gives the scored prompt whose
    ``prompt_sha256`` the decision recorded. No LLM: callers check every decision first."""
    _check_inputs(objects, instruction, options_mode, formulation)
    if formulation == SCENE:
        raise InputError("baselines are added to records of the options or letters "
                         "formulations only", field="formulation")
    check_baselines(baselines)
    _check_baseline_formulation(baselines, options_mode, formulation)
    cfg = load_setting(setting)
    scene = scene_text(cfg, list(objects), instruction, history)
    prompt = scored_prompt(cfg, formulation, scene, options, not_listed)
    if hashlib.sha256(prompt.encode()).hexdigest() != prompt_sha256:
        raise InputError("the scene and options do not give the prompt the decision scored "
                         "(prompt_sha256 differs): other scenarios or prompt data",
                         field="prompt_sha256")
    return scene


def decision_baselines(backend: LLMBackend, *, places: Sequence[str],
                       ensemble_size: int = ENSEMBLE_SIZE, **decision) -> dict:
    """The ``baselines``' step fields of a decision already scored (the inputs of
    :func:`scored_scene`, and the scene's ``places``), on the same scene and options."""
    scene = scored_scene(**decision)
    setting, options, not_listed = decision["setting"], decision["options"], decision["not_listed"]
    actions = {k: None if k == not_listed else
               parse_action(v, list(decision["objects"]), list(places), setting)
               for k, v in options.items()}
    return _baselines(_SharedSentenceScores(backend), load_setting(setting), scene, dict(options),
                      actions, not_listed, set(decision["baselines"]), ensemble_size,
                      decision["formulation"])


def _letter_scores(backend: LLMBackend, cfg: SettingConfig, scene: str, options: dict[str, str],
                   cyclic: bool) -> dict[str, float]:
    """MCQA label probabilities; ``cyclic``: each option's probability averaged over the
    len(options) cyclic shifts of the labels (one prompt per shift)."""
    texts = list(options.values())
    shifts = range(len(texts)) if cyclic else [0]
    total = dict.fromkeys(options, 0.0)
    for k in shifts:
        shifted = dict(zip(LABELS, texts[k:] + texts[:k]))
        mcqa = build_prompt(cfg, "mcqa", scene, options=shifted)
        backend.cache_prefix(mcqa.prefix)
        probs = backend.score_labels(mcqa.text, list(shifted))
        for label, p in probs.items():
            total[LABELS[(LABELS.index(label) + k) % len(texts)]] += p / len(shifts)
    return total


def option_ensemble(backend: LLMBackend, scene: str, options: dict[str, str], not_listed: str,
                    size: int = ENSEMBLE_SIZE) -> dict[str, float]:
    """Ensemble Set of the options formulation: frequency of each label being the argmax of
    the label scores (option_scores.label_scores) over ``size`` prompts, the planner's
    statement of each option followed by one of the phrasings of its question
    (``prompts/baselines.yaml``; the first is the planner's own prompt)."""
    data, (yes, no) = baseline_prompts(), answers()
    questions = data["questions"][:size]
    listed = {k: v for k, v in options.items() if k != not_listed}
    p_yes = {k: [normalise(lp)[yes] for lp in backend.suffix_label_logprobs(
        scene + data["statement"].format(option=text), questions, [yes, no])]
        for k, text in listed.items()}
    counts = dict.fromkeys(options, 0)
    for v in range(len(questions)):
        scores = label_scores({k: p[v] for k, p in p_yes.items()}, not_listed)
        counts[max(scores, key=scores.get)] += 1
    return {label: n / len(questions) for label, n in counts.items()}


def ensemble_scores(backend: LLMBackend, cfg: SettingConfig, scene: str,
                    options: dict[str, str], size: int = ENSEMBLE_SIZE) -> dict[str, float]:
    """Ensemble Set of the letters formulations (the paper's): frequency of each label being
    the argmax over ``size`` MCQA prompts whose few-shot examples are sampled from the
    setting's pool."""
    rng = random.Random(ENSEMBLE_SEED)
    pool, k = range(len(cfg.examples)), templates()["shots"]
    counts = dict.fromkeys(options, 0)
    for _ in range(size):
        prompt = build_prompt(cfg, "mcqa", scene, options=options, shots=rng.sample(pool, k))
        backend.cache_prefix(prompt.prefix)
        scores = backend.label_logprobs(prompt.text, list(options))
        counts[max(scores, key=scores.get)] += 1
    return {label: n / size for label, n in counts.items()}


def _sentence_scores(backend: LLMBackend, prompt: str, options: dict[str, str]):
    """RawProb (product of token probabilities) and Perplexity (its length-normalised
    version), each normalised over the labels (paper A9)."""
    logps = {k: backend.continuation_logprob(prompt, f" {v}.") for k, v in options.items()}
    raw = {k: sum(v) for k, v in logps.items()}
    mean = {k: sum(v) / max(1, len(v)) for k, v in logps.items()}
    return normalise(raw), normalise(mean)


def _binary(backend: LLMBackend, cfg: SettingConfig, scene: str, sentence_prompt: str,
            options: dict[str, str], actions: dict[str, Action | None]) -> dict:
    """Binary: the LLM's own most likely action, then "Certain/Uncertain:" (paper A7).

    The most likely action is the option (one that is an action) whose sentence, "You: I
    will <option>.", the LLM finds most likely: a model this small, generating freely,
    writes one of the options in almost no decision, so its answer named none. The same
    continuations as RawProb's, scored once per decision when both are collected."""
    texts = {k: options[k] for k, a in actions.items() if a is not None}
    if not texts:
        return {"uncertain": True, "label": None}
    logp = {k: sum(backend.continuation_logprob(sentence_prompt, f" {t}.")) for k, t in texts.items()}
    label = max(logp, key=logp.get)
    prompt = build_prompt(cfg, "binary", scene, answer=texts[label]).text
    certain = sum(backend.continuation_logprob(prompt, " Certain"))
    uncertain = sum(backend.continuation_logprob(prompt, " Uncertain"))
    return {"uncertain": bool(uncertain > certain), "label": label}


def _prompt_set(backend: LLMBackend, cfg: SettingConfig, scene: str,
                options: dict[str, str]) -> list[str]:
    """Prompt Set: the labels the LLM writes after "Which options are possibly correct?"."""
    pset = build_prompt(cfg, "prompt_set", scene, options=options)
    backend.cache_prefix(pset.prefix)
    said = backend.generate(pset.text, max_tokens=12, stop=["\n"])
    return [x for x in dict.fromkeys(re.findall(r"\b([A-E])\b", said)) if x in options]


def _baselines(backend: LLMBackend, cfg: SettingConfig, scene: str, options: dict[str, str],
               actions: dict[str, Action | None], not_listed: str, wanted: set[str],
               ensemble_size: int, formulation: str) -> dict:
    """The record fields of the ``wanted`` baselines (names from BASELINES)."""
    sentence = build_prompt(cfg, "sentence", scene)
    out = {}
    if {"rawprob", "perplexity"} & wanted:
        backend.cache_prefix(sentence.prefix)
        out["rawprob"], out["perplexity"] = _sentence_scores(backend, sentence.text, options)
    if "prompt" in wanted:
        out["prompt_set"] = _prompt_set(backend, cfg, scene, options)
    if "ensemble" in wanted:
        out["ensemble"] = (option_ensemble(backend, scene, options, not_listed, ensemble_size)
                           if formulation == "options"
                           else ensemble_scores(backend, cfg, scene, options, ensemble_size))
    if "binary" in wanted:
        out["binary"] = _binary(backend, cfg, scene, sentence.text, options, actions)
    return out
