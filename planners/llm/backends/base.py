"""The one LLM interface the planner uses, and the error every backend raises."""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Sequence

from calibration.errors import InputError, locate, one_line, redact


class BackendError(Exception):
    """The LLM backend cannot answer (server down, timeout, bad reply, bad model, missing
    label). Not bad input: the CLI reports it as "the LLM backend failed" with exit status 3.
    The message is one line, with credentials (API keys, a URL's user:password) redacted."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 field: str | None = None):
        super().__init__(one_line(redact(locate(message, path=path, line=line, field=field))))
        self.message, self.path, self.line, self.field = redact(message), path, line, field


def normalise(logprobs: dict[str, float]) -> dict[str, float]:
    """Softmax over the labels' log-probabilities: probabilities summing to 1.

    Every value must be a number, not NaN nor +infinity, and at least one finite (-infinity
    is probability 0); otherwise a BackendError: no probability is invented."""
    if not logprobs:
        raise BackendError("no log-probabilities to normalise", field="labels")
    for label, v in logprobs.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v == math.inf:
            raise BackendError(f"log-probability of {label!r} is {v!r}, not a number <= 0",
                               field="labels")
    top = max(logprobs.values())
    if top == -math.inf:
        raise BackendError("every label has log-probability -infinity: no distribution",
                           field="labels")
    weights = {k: math.exp(v - top) for k, v in logprobs.items()}
    total = math.fsum(weights.values())
    probs = {k: w / total for k, w in weights.items()}
    if not all(math.isfinite(p) for p in probs.values()):
        raise BackendError(f"normalising {logprobs} gives non-finite probabilities",
                           field="labels")
    return probs


class LLMBackend(ABC):
    """Next-token label scores, text generation and per-token log-probs of a continuation."""

    @abstractmethod
    def label_logprobs(self, prompt: str, labels: Sequence[str]) -> dict[str, float]:
        """Log-probability of the token ``" " + label`` right after ``prompt``, per label."""

    def score_labels(self, prompt: str, labels: Sequence[str]) -> dict[str, float]:
        """Next-token probabilities of " A", " B", ... after ``prompt``, normalised over labels."""
        if not labels or len(set(labels)) != len(labels):
            raise InputError(f"labels must be distinct and non-empty, got {list(labels)}",
                             field="labels")
        return normalise(self.label_logprobs(prompt, labels))

    def suffix_label_logprobs(self, prefix: str, suffixes: Sequence[str],
                              labels: Sequence[str]) -> list[dict[str, float]]:
        """``label_logprobs(prefix + suffix, labels)`` for each suffix (backends may share
        the prefix's evaluation between the suffixes)."""
        return [self.label_logprobs(prefix + s, labels) for s in suffixes]

    def parallel_label_logprobs(self, prefix: str, suffixes: Sequence[str],
                                labels: Sequence[str]) -> list[dict[str, float]]:
        """Like ``suffix_label_logprobs``; backends may decode the suffixes together, as
        parallel sequences on the prefix (numbers then depend on that batching)."""
        return self.suffix_label_logprobs(prefix, suffixes, labels)

    @abstractmethod
    def generate(self, prompt: str, max_tokens: int = 64, temperature: float = 0.0,
                 stop: Sequence[str] = (), seed: int = 0) -> str:
        """The completion of ``prompt`` (greedy at temperature 0; seeded sampling otherwise)."""

    @abstractmethod
    def continuation_logprob(self, prompt: str, text: str) -> list[float]:
        """Natural-log probability of each token of ``text`` following ``prompt``."""

    def cache_prefix(self, prefix: str) -> None:
        """Hint that many prompts start with ``prefix`` (evaluate it once and keep it)."""

    def describe(self) -> dict:
        """Identification for record metadata (backend kind, model, ...)."""
        return {"backend": type(self).__name__}
