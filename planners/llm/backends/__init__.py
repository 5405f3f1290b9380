"""LLM backends behind one interface: llama.cpp in process, or an OpenAI-compatible server.

``make_backend(BackendConfig(...))`` builds either from a typed config (YAML-loadable).
"""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from planners.llm.backends.base import BackendError, LLMBackend, normalise
from planners.llm.backends.embedded import (SCENE_ADAPTER, SHIPPED_ADAPTER, EmbeddedBackend,
                                            adapter_card, model_sha256, packaged_model_path)
from planners.llm.backends.openai_http import OpenAIBackend

__all__ = ["SCENE_ADAPTER", "SHIPPED_ADAPTER", "adapter_card", "BackendConfig", "BackendError", "EmbeddedBackend", "LLMBackend", "OpenAIBackend",
           "make_backend", "model_sha256", "normalise", "packaged_model_path"]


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
