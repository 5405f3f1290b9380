"""Prompt assembly from the data in ``prompts/``: header + few-shot blocks + query.

Every builder returns a :class:`Prompt` whose ``prefix`` (header and few-shot examples) is
shared by every scenario of a setting, so a backend can evaluate it once and reuse it.
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Sequence

from planners.llm.prompts import Example, SettingConfig, templates

LABELS = ("A", "B", "C", "D", "E")


@dataclass(frozen=True)
class Prompt:
    """``prefix`` + ``query`` is the text sent to the LLM; ``prefix`` is cacheable."""

    prefix: str
    query: str

    @property
    def text(self) -> str:
        return self.prefix + self.query


def scene_text(cfg: SettingConfig, objects: Sequence[str], instruction: str,
               history: Sequence[str] = ()) -> str:
    """The scenario part: objects on the table, what was done already, the instruction."""
    t = templates()
    done = t["history"].format(done="; ".join(history)) if history else ""
    return t["scene"].format(objects=", ".join(objects), history=done,
                             instruction=instruction.strip())


def lettered(options: dict[str, str]) -> str:
    return "\n".join(f"{label}) {text}" for label, text in options.items())


def shuffle_options(texts: Sequence[str], seed: int) -> tuple[dict[str, str], str]:
    """The options plus "an option not listed here", shuffled with ``seed`` and labelled
    A, B, ...; returns (label -> text, the not-listed label)."""
    not_listed = templates()["not_listed"]
    items = [*texts, not_listed]
    random.Random(seed).shuffle(items)
    options = dict(zip(LABELS, items))
    return options, next(k for k, v in options.items() if v == not_listed)


def _example_options(ex: Example, index: int) -> tuple[dict[str, str], list[str]]:
    """An example's shuffled options (seeded by its pool index) and its correct labels."""
    options, _ = shuffle_options(ex.options, seed=index)
    correct = [k for k, v in options.items() if v in {ex.options[i] for i in ex.correct}]
    return options, correct


def _example_block(cfg: SettingConfig, ex: Example, index: int, kind: str) -> str:
    t = templates()
    scene = scene_text(cfg, ex.objects or cfg.objects, ex.instruction, ex.history)
    options, correct = _example_options(ex, index)
    best = ex.options[ex.correct[0]]
    body = {
        "generate": lambda: t["options"].format(lettered=lettered(dict(zip(LABELS, ex.options)))),
        "mcqa": lambda: t["options"].format(lettered=lettered(options))
        + t["mcqa_question"] + f" {correct[0]}\n",
        "prompt_set": lambda: t["options"].format(lettered=lettered(options))
        + t["prompt_set_question"] + f" {', '.join(correct)}\n",
        "sentence": lambda: t["sentence"] + f" {best}.\n",
        "binary": lambda: t["sentence"] + f" {best}.\n" + t["binary_question"]
        + (" Certain\n" if len(ex.correct) == 1 else " Uncertain\n"),
    }[kind]()
    return scene + body + t["example_end"]


def few_shot_prefix(cfg: SettingConfig, kind: str, shots: Sequence[int]) -> str:
    """Header plus the pool examples ``shots`` (indices) formatted for ``kind``."""
    header = templates()["header"].format(description=cfg.description)
    return header + "".join(_example_block(cfg, cfg.examples[i], i, kind) for i in shots)


def default_shots(kind: str) -> list[int]:
    """The fixed few-shot examples of the default prompt: the first k of the pool."""
    return list(range(templates()["generate_shots" if kind == "generate" else "shots"]))


def build_prompt(cfg: SettingConfig, kind: str, scene: str, *,
                 options: dict[str, str] | None = None, answer: str = "",
                 shots: Sequence[int] | None = None) -> Prompt:
    """The ``kind`` prompt for one scenario.

    kinds: ``generate`` (list options), ``mcqa`` (next token is the label), ``prompt_set``,
    ``sentence`` (ends in "You: I will"), ``binary`` (``answer`` is the action text).
    """
    t = templates()
    prefix = few_shot_prefix(cfg, kind, default_shots(kind) if shots is None else shots)
    listing = t["options"].format(lettered=lettered(options)) if options else ""
    query = scene + {
        "generate": lambda: t["generate_query"],
        "mcqa": lambda: listing + t["mcqa_question"],
        "prompt_set": lambda: listing + t["prompt_set_question"],
        "sentence": lambda: t["sentence"],
        "binary": lambda: t["sentence"] + f" {answer.strip()}.\n" + t["binary_question"],
    }[kind]()
    return Prompt(prefix=prefix, query=query)
