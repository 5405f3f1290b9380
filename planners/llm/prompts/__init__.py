"""Prompt data: one YAML file per setting (scene text, grammar words, few-shot pool) and
``templates.yaml`` (the prompt formats shared by every setting)."""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from calibration.errors import InputError, describe_validation

_DIR = Path(__file__).parent
SETTINGS = ("tabletop", "sorting", "bimanual", "kitchen")


class Example(BaseModel):
    """One few-shot scenario: the options it shows and which of them are acceptable."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    objects: list[str] | None = None
    instruction: str
    history: list[str] = []
    options: list[str] = Field(min_length=4, max_length=4)
    correct: list[int] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self):
        if not all(0 <= i < 4 for i in self.correct):
            raise ValueError(f"correct indices must be in 0..3, got {self.correct}")
        return self


class SettingConfig(BaseModel):
    """A setting's scene description, action grammar words and few-shot pool."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str
    description: str
    objects: list[str]
    places: list[str]
    arms: bool = False
    aliases: dict[str, list[str]] = {}
    render: dict[str, str] = {}
    surfaces: list[str] = []
    fixed: list[str] = []
    groupable: list[str] = []
    relations: list[str] = []
    plain_object_targets: bool = False
    synonyms: dict[str, list[str]] = {}
    # Instruction words that say how many objects move (absent: the count is no cue).
    counts: dict[str, list[int]] = {}
    # Grounded options' pre-ranking also counts matching two-word phrases ("blue block").
    match_phrases: bool = False
    # Grounded options: how many word-overlap candidates the LLM ranks for the four options.
    shortlist: int = Field(8, ge=4)
    examples: list[Example] = Field(min_length=20)


def _load_yaml(path: Path) -> dict:
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise InputError(f"invalid YAML: {e}", path=str(path)) from None


@functools.lru_cache(maxsize=None)
def load_setting(name: str) -> SettingConfig:
    """The setting's config from ``prompts/<name>.yaml`` (InputError for unknown names)."""
    if name not in SETTINGS:
        raise InputError(f"unknown setting {name!r}; choose one of {', '.join(SETTINGS)}",
                         field="setting")
    path = _DIR / f"{name}.yaml"
    try:
        return SettingConfig(name=name, **_load_yaml(path))
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, path=str(path), field=field) from None


@functools.lru_cache(maxsize=None)
def templates() -> dict[str, str]:
    """The prompt formats (``templates.yaml``), each a ``str.format`` template."""
    return _load_yaml(_DIR / "templates.yaml")


@functools.lru_cache(maxsize=None)
def template_sha256(name: str) -> str:
    """SHA-256 of the prompt data a setting's prompts are made from (its YAML + templates)."""
    load_setting(name)  # InputError for unknown names
    digest = hashlib.sha256()
    for path in (_DIR / "templates.yaml", _DIR / f"{name}.yaml"):
        digest.update(path.read_bytes())
    return digest.hexdigest()
