"""An OpenAI-compatible ``/v1/completions`` server (llama_cpp.server, vLLM, OpenAI, ...).

Label scores come from the returned ``top_logprobs``; a label missing from them is an error
(no probability is invented). The API key is read from an environment variable and only
ever sent in the Authorization header, never logged or put in a message.
"""
from __future__ import annotations

import json
import os
import socket
import time
import urllib.error
import urllib.request
from typing import Sequence

from planners.llm.backends.base import BackendError, LLMBackend

TOP_LOGPROBS = 20


class OpenAIBackend(LLMBackend):
    """Completions over HTTP with timeouts and retries (exponential backoff)."""

    def __init__(self, base_url: str, model: str, api_key_env: str = "OPENAI_API_KEY",
                 timeout_s: float = 30, retries: int = 3, backoff_s: float = 0.5):
        base = base_url.rstrip("/")
        self.url = base + ("/completions" if base.endswith("/v1") else "/v1/completions")
        self.base_url, self.model = base_url, model
        self.api_key_env, self.timeout_s = api_key_env, timeout_s
        self.retries, self.backoff_s = max(1, retries), backoff_s

    def _post(self, body: dict) -> dict:
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(self.api_key_env)
        if key:
            headers["Authorization"] = f"Bearer {key}"
        data = json.dumps({"model": self.model, **body}).encode()
        problem = ""
        for attempt in range(self.retries):
            if attempt:
                time.sleep(self.backoff_s * 2 ** (attempt - 1))
            req = urllib.request.Request(self.url, data=data, headers=headers, method="POST")
            try:
                with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                    return json.loads(resp.read())
            except urllib.error.HTTPError as e:
                problem = f"HTTP {e.code} {e.reason}"
                if e.code < 500 and e.code != 429:
                    raise BackendError(f"LLM server {self.url} refused the request: {problem}"
                                       + (" (check the API key)" if e.code in (401, 403) else ""),
                                       field="base_url") from None
            except (TimeoutError, socket.timeout):
                problem = f"no answer within {self.timeout_s:g} s (timeout)"
            except urllib.error.URLError as e:
                reason = e.reason
                if isinstance(reason, (TimeoutError, socket.timeout)):
                    problem = f"no answer within {self.timeout_s:g} s (timeout)"
                else:
                    problem = f"cannot connect ({reason}); is the server running?"
            except (ConnectionError, OSError) as e:
                problem = f"connection failed ({e})"
            except json.JSONDecodeError:
                problem = "the reply is not JSON"
        raise BackendError(f"LLM server {self.url}: {problem} after {self.retries} attempt(s)",
                           field="base_url")

    @staticmethod
    def _choice(reply: dict) -> dict:
        try:
            return reply["choices"][0]
        except (KeyError, IndexError, TypeError):
            raise BackendError("LLM server reply has no choices", field="base_url") from None

    def label_logprobs(self, prompt: str, labels: Sequence[str]) -> dict[str, float]:
        reply = self._post({"prompt": prompt, "max_tokens": 1, "temperature": 0.0,
                            "logprobs": TOP_LOGPROBS})
        try:
            top = self._choice(reply)["logprobs"]["top_logprobs"][0]
        except (KeyError, IndexError, TypeError):
            raise BackendError("LLM server returned no top_logprobs (llama_cpp.server needs "
                               "--logits_all true)", field="base_url") from None
        missing = [label for label in labels if f" {label}" not in top]
        if missing:
            raise BackendError(f"label token(s) {', '.join(repr(' ' + m) for m in missing)} not "
                               f"among the server's top {TOP_LOGPROBS} next tokens; their "
                               "probability is unknown", field="labels")
        return {label: float(top[f" {label}"]) for label in labels}

    def continuation_logprob(self, prompt: str, text: str) -> list[float]:
        reply = self._post({"prompt": prompt + text, "max_tokens": 1, "temperature": 0.0,
                            "logprobs": 1, "echo": True})
        try:
            lp = self._choice(reply)["logprobs"]
            pairs = zip(lp["text_offset"], lp["token_logprobs"])
            return [float(v) for off, v in pairs
                    if len(prompt) <= off < len(prompt) + len(text) and v is not None]
        except (KeyError, TypeError):
            raise BackendError("LLM server returned no token_logprobs for echo",
                               field="base_url") from None

    def generate(self, prompt: str, max_tokens: int = 64, temperature: float = 0.0,
                 stop: Sequence[str] = (), seed: int = 0) -> str:
        body = {"prompt": prompt, "max_tokens": max_tokens, "temperature": temperature,
                "seed": seed}
        if stop:
            body["stop"] = list(stop)
        return str(self._choice(self._post(body)).get("text", ""))

    def describe(self) -> dict:
        return {"backend": "openai", "model": self.model, "base_url": self.base_url}
