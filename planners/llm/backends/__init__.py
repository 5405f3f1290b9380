"""LLM backends behind one interface: llama.cpp in process, or an OpenAI-compatible server.

``make_backend(BackendConfig(...))`` builds either from a typed config (YAML-loadable);
``backend_config`` reads a config from the command line's words or a YAML file, and
``backend_for`` keeps one backend per process and config.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from calibration.atomic import read_text
from calibration.errors import InputError, describe_validation

from planners.llm.backends.base import BackendError, LLMBackend, normalise
from planners.llm.backends.embedded import (SCENE_ADAPTER, SHIPPED_ADAPTER, EmbeddedBackend,
                                            adapter_card, model_sha256, packaged_model_path)
from planners.llm.backends.openai_http import OpenAIBackend

__all__ = ["SCENE_ADAPTER", "SHIPPED_ADAPTER", "BackendConfig", "BackendError", "EmbeddedBackend", "LLMBackend",
           "OpenAIBackend", "adapter_card", "backend_config", "backend_for", "make_backend", "model_sha256",
           "normalise", "packaged_model_path"]


class BackendConfig(BaseModel):
    """Which LLM to use. ``embedded``: a GGUF via llama.cpp (None = the packaged Gemma 3
    270M) with a LoRA adapter (None = the shipped fine-tuned one); ``embedded-base``: the
    same model without adapter; ``openai``: an OpenAI-compatible server at ``base_url``
    serving ``model``."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["embedded", "embedded-base", "openai"] = "embedded"
    model_path: str | None = None
    adapter_path: str | None = None
    n_threads: int = Field(1, ge=1)
    n_ctx: int = Field(2048, ge=256)
    seed: int = 0
    base_url: str | None = None
    model: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = Field(30, gt=0)
    retries: int = Field(3, ge=1)

    @model_validator(mode="after")
    def _openai_needs_url(self):
        if self.kind == "openai" and not (self.base_url and self.model):
            raise ValueError("the openai backend needs base_url and model")
        return self


def make_backend(config: BackendConfig) -> LLMBackend:
    """The backend ``config`` describes."""
    if config.kind == "openai":
        return OpenAIBackend(config.base_url, config.model, api_key_env=config.api_key_env,
                             timeout_s=config.timeout_s, retries=config.retries)
    adapter = None
    if config.kind == "embedded":
        adapter = config.adapter_path or SHIPPED_ADAPTER
        if not config.adapter_path and not SHIPPED_ADAPTER.is_file():
            raise BackendError(f"the shipped adapter {SHIPPED_ADAPTER} is missing: run "
                               "'knowno finetune', or use the bare model (embedded-base)",
                               field="backend")
    return EmbeddedBackend(config.model_path, n_threads=config.n_threads, n_ctx=config.n_ctx,
                           seed=config.seed, adapter_path=adapter)


def backend_config(spec: str) -> str:
    """``"embedded"`` (with the shipped adapter), ``"embedded-base"`` (the bare model) or a
    backend config YAML file, validated, as BackendConfig JSON."""
    if spec in ("embedded", "embedded-base"):
        return BackendConfig(kind=spec).model_dump_json()
    text = read_text(spec, "backend config")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise InputError(f"not valid YAML: {e}", path=spec) from None
    try:
        return BackendConfig.model_validate(data or {}).model_dump_json()
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, path=spec, field=field) from None


@lru_cache(maxsize=2)
def backend_for(config_json: str):
    """One LLM backend per process and config (loading the model is the slow part)."""
    return make_backend(BackendConfig.model_validate_json(config_json))
