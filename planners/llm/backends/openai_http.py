"""An OpenAI-compatible ``/v1/completions`` server (llama_cpp.server, vLLM, OpenAI, ...).

Label scores come from the returned ``top_logprobs``; a label missing from them is an error
(no probability is invented). Every reply is validated: it must be HTTP, complete, JSON of
the expected shape, with log-probabilities that are finite numbers <= 0.

``timeout_s`` is a total deadline per request, retries included: every send and receive
on the connection waits at most the time left (:class:`_DeadlineSocket`), so a server that
answers one byte at a time cannot hold a call longer, and no other thread is involved (none
is left blocked in a read when the call has failed). The API key is read from an environment
variable and only ever sent in the Authorization header; credentials in ``base_url``
(``http://user:password@host``) are sent as HTTP basic auth. Neither appears in a message.
"""
from __future__ import annotations

import base64
import http.client
import json
import math
import os
import io
import socket
import time
import urllib.parse
from typing import Sequence

from calibration.errors import InputError, register_secret
from planners.llm.backends.base import BackendError, LLMBackend

TOP_LOGPROBS = 20
TIMEOUT_MAX_S = 3600.0  # one request; a longer wait is a hung server
REPLY_MAX_BYTES = 64 * 2**20  # a completion reply is kilobytes; an echo of a long prompt, a few MB
RETRY_STATUSES = (429, 500, 502, 503, 504)


class _Failure(Exception):
    """One attempt failed; ``retry`` says whether another attempt may help."""

    def __init__(self, problem: str, retry: bool = True):
        super().__init__(problem)
        self.problem, self.retry = problem, retry


class _DeadlineSocket:
    """A connected socket whose every send and receive ends by ``deadline``
    (``time.monotonic``): each call's timeout is the time left, and none is left is
    TimeoutError. Everything else is the socket's."""

    def __init__(self, sock: socket.socket, deadline: float):
        self._sock, self._deadline = sock, deadline

    def _left(self) -> None:
        left = self._deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError("the deadline has passed")
        self._sock.settimeout(left)

    def sendall(self, data) -> None:
        self._left()
        self._sock.sendall(data)

    def recv_into(self, buffer, nbytes: int = 0) -> int:
        self._left()
        return self._sock.recv_into(buffer, nbytes)

    def makefile(self, mode: str = "rb", *args, **kwargs):
        """A reader of the reply through this object; as socket.makefile, closing the
        connection before the reader (http.client does) keeps the socket open for it."""
        self._sock._io_refs += 1
        return io.BufferedReader(socket.SocketIO(self, "rb"))

    def _decref_socketios(self) -> None:
        self._sock._decref_socketios()

    def __getattr__(self, name):
        return getattr(self._sock, name)


def _connection(scheme: str, host: str, port: int | None, deadline: float):
    """An http.client connection whose socket is a :class:`_DeadlineSocket` once connected
    (connecting, and the TLS handshake, wait at most the time left)."""
    base = http.client.HTTPSConnection if scheme == "https" else http.client.HTTPConnection

    class Connection(base):
        def connect(self):
            super().connect()
            self.sock = _DeadlineSocket(self.sock, deadline)
    return Connection(host, port, timeout=max(deadline - time.monotonic(), 1e-3))


def _is_logprob(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and v <= 0


class OpenAIBackend(LLMBackend):
    """Completions over HTTP with a deadline, retries (exponential backoff) and validated replies."""

    def __init__(self, base_url: str, model: str, api_key_env: str = "OPENAI_API_KEY",
                 timeout_s: float = 30, retries: int = 3, backoff_s: float = 0.5):
        parts = urllib.parse.urlsplit(str(base_url))
        register_secret(parts.password)
        register_secret(parts.username if parts.password is None else None)
        try:
            port = parts.port
        except ValueError:
            port = -1
        if parts.scheme not in ("http", "https") or not parts.hostname or port == -1:
            raise InputError("base_url must be an http:// or https:// URL with a host (and "
                             "a numeric port, if any)", field="base_url")
        if isinstance(timeout_s, bool) or not (0 < float(timeout_s) <= TIMEOUT_MAX_S):
            raise InputError(f"timeout must be a number of seconds in (0, {TIMEOUT_MAX_S:g}] "
                             f"(TIMEOUT_MAX_S), got {timeout_s!r}", field="timeout_s")
        host = parts.hostname if ":" not in parts.hostname else f"[{parts.hostname}]"
        netloc = host + ("" if parts.port is None else f":{parts.port}")
        clean = urllib.parse.urlunsplit((parts.scheme, netloc, parts.path, parts.query, ""))
        path = parts.path.rstrip("/")
        path += "/completions" if path.endswith("/v1") else "/v1/completions"
        self.url = urllib.parse.urlunsplit((parts.scheme, netloc, path, parts.query, ""))
        self._scheme, self._host, self._port = parts.scheme, parts.hostname, parts.port
        self._target = path + (f"?{parts.query}" if parts.query else "")
        self._basic = None
        if parts.username is not None:
            creds = f"{urllib.parse.unquote(parts.username)}:{urllib.parse.unquote(parts.password or '')}"
            register_secret(urllib.parse.unquote(parts.password or "") or None)
            self._basic = "Basic " + base64.b64encode(creds.encode()).decode()
        self.base_url, self.model = clean, model
        self.api_key_env, self.timeout_s = api_key_env, float(timeout_s)
        self.retries, self.backoff_s = max(1, retries), backoff_s

    # --- transport ------------------------------------------------------------------

    def _headers(self) -> dict:
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(self.api_key_env)
        if key:
            register_secret(key)
            headers["Authorization"] = f"Bearer {key}"
        elif self._basic:
            headers["Authorization"] = self._basic
        return headers

    def _attempt(self, data: bytes, headers: dict, deadline: float) -> dict:
        """One POST, all of it (connect, send, headers, body) before ``deadline``."""
        if deadline <= time.monotonic():
            raise _Failure(self._timeout(), retry=False)
        conn = _connection(self._scheme, self._host, self._port, deadline)

        def late(problem: str) -> str:  # a failure at the deadline is the deadline's
            return self._timeout() if time.monotonic() >= deadline else problem
        try:
            conn.request("POST", self._target, body=data, headers=headers)
            resp = conn.getresponse()
            status, reason = resp.status, resp.reason
            body = self._body(resp)
        except (TimeoutError, socket.timeout):
            raise _Failure(self._timeout()) from None
        except http.client.RemoteDisconnected:
            raise _Failure(late("the server closed the connection without a reply")) from None
        except http.client.IncompleteRead as e:
            raise _Failure(late(f"the reply was cut short ({len(e.partial)} bytes of the body)")) from None
        except (http.client.BadStatusLine, http.client.LineTooLong) as e:
            problem = "the reply is not HTTP" if isinstance(e, http.client.BadStatusLine) \
                else "the reply has an over-long header line"
            raise _Failure(late(problem)) from None
        except http.client.HTTPException as e:
            raise _Failure(late(f"the reply is not valid HTTP ({type(e).__name__})")) from None
        except ConnectionRefusedError:
            raise _Failure("cannot connect (connection refused); is the server running?") from None
        except socket.gaierror as e:
            raise _Failure(f"cannot resolve the host ({e.strerror})") from None
        except OSError as e:
            raise _Failure(late(f"connection failed ({e.strerror or type(e).__name__})")) from None
        finally:
            conn.close()
        if status >= 400:
            problem = f"HTTP {status} {reason}".strip()
            if status not in RETRY_STATUSES:
                raise _Failure(f"refused the request: {problem}"
                               + (" (check the API key)" if status in (401, 403) else ""),
                               retry=False)
            raise _Failure(problem)
        if len(body) > REPLY_MAX_BYTES:
            raise _Failure(f"the reply is larger than {REPLY_MAX_BYTES // 2**20} MiB", retry=False)
        try:
            reply = json.loads(body)
        except RecursionError:
            raise _Failure("the reply is JSON nested too deeply") from None
        except ValueError:  # not JSON, not UTF-8, or a number Python will not convert
            raise _Failure("the reply is not JSON") from None
        if not isinstance(reply, dict):
            raise _Failure(f"the reply is a JSON {type(reply).__name__}, not an object")
        return reply

    @staticmethod
    def _body(resp: http.client.HTTPResponse) -> bytes:
        """The whole body, at most REPLY_MAX_BYTES (+1, to tell a larger one): short of its
        Content-Length or of its last chunk is http.client.IncompleteRead."""
        if resp.length is not None:  # Content-Length: read() raises IncompleteRead when short
            if resp.length > REPLY_MAX_BYTES:
                raise _Failure(f"the reply is larger than {REPLY_MAX_BYTES // 2**20} MiB",
                               retry=False)
            return resp.read()
        chunks, size = [], 0  # chunked, or until the server closes
        while size <= REPLY_MAX_BYTES:
            chunk = resp.read(min(2**16, REPLY_MAX_BYTES + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)

    def _timeout(self) -> str:
        return f"no complete answer within {self.timeout_s:g} s (timeout)"

    def _post(self, body: dict) -> dict:
        data = json.dumps({"model": self.model, **body}).encode()
        headers = self._headers()
        deadline = time.monotonic() + self.timeout_s
        failure, attempts = None, 0
        for attempt in range(self.retries):
            if attempt:
                pause = self.backoff_s * 2 ** (attempt - 1)
                if time.monotonic() + pause >= deadline:
                    break
                time.sleep(pause)
            attempts += 1
            try:
                return self._attempt(data, headers, deadline)
            except _Failure as f:
                failure = f
                if not f.retry:
                    break
        raise BackendError(f"LLM server {self.url}: {failure.problem} "
                           f"(after {attempts} attempt{'s' if attempts > 1 else ''})",
                           field="base_url")

    # --- replies --------------------------------------------------------------------

    def _bad(self, what: str) -> BackendError:
        return BackendError(f"LLM server {self.url}: {what}", field="base_url")

    def _choice(self, reply: dict) -> dict:
        choices = reply.get("choices")
        if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
            raise self._bad("the reply has no choices")
        return choices[0]

    def label_logprobs(self, prompt: str, labels: Sequence[str]) -> dict[str, float]:
        reply = self._post({"prompt": prompt, "max_tokens": 1, "temperature": 0.0,
                            "logprobs": TOP_LOGPROBS})
        lp = self._choice(reply).get("logprobs")
        top = lp.get("top_logprobs") if isinstance(lp, dict) else None
        if not isinstance(top, list) or not top:
            raise self._bad("the reply has no top_logprobs (llama_cpp.server needs "
                            "--logits_all true)")
        top = top[0]
        if not isinstance(top, dict):
            raise self._bad(f"top_logprobs[0] is a JSON {type(top).__name__}, not an object "
                            "of token log-probabilities")
        missing = [label for label in labels if f" {label}" not in top]
        if missing:
            raise BackendError(f"label token(s) {', '.join(repr(' ' + m) for m in missing)} not "
                               f"among the server's top {TOP_LOGPROBS} next tokens; their "
                               "probability is unknown", field="labels")
        for label in labels:
            if not _is_logprob(top[f" {label}"]):
                raise self._bad(f"the log-probability of {' ' + label!r} is "
                                f"{json.dumps(top[f' {label}'])[:40]}, not a finite number <= 0")
        return {label: float(top[f" {label}"]) for label in labels}

    def continuation_logprob(self, prompt: str, text: str) -> list[float]:
        reply = self._post({"prompt": prompt + text, "max_tokens": 1, "temperature": 0.0,
                            "logprobs": 1, "echo": True})
        lp = self._choice(reply).get("logprobs")
        offsets = lp.get("text_offset") if isinstance(lp, dict) else None
        values = lp.get("token_logprobs") if isinstance(lp, dict) else None
        if not isinstance(offsets, list) or not isinstance(values, list) or len(offsets) != len(values):
            raise self._bad("the reply has no token_logprobs and text_offset of one length "
                            "for echo")
        out = []
        for off, v in zip(offsets, values):
            if isinstance(off, bool) or not isinstance(off, int):
                raise self._bad(f"a text_offset is {json.dumps(off)[:40]}, not an integer")
            if len(prompt) <= off < len(prompt) + len(text) and v is not None:
                if not _is_logprob(v):
                    raise self._bad(f"a token log-probability is {json.dumps(v)[:40]}, not a "
                                    "finite number <= 0")
                out.append(float(v))
        return out

    def generate(self, prompt: str, max_tokens: int = 64, temperature: float = 0.0,
                 stop: Sequence[str] = (), seed: int = 0) -> str:
        body = {"prompt": prompt, "max_tokens": max_tokens, "temperature": temperature,
                "seed": seed}
        if stop:
            body["stop"] = list(stop)
        text = self._choice(self._post(body)).get("text", "")
        if not isinstance(text, str):
            raise self._bad(f"the reply's text is a JSON {type(text).__name__}, not a string")
        return text

    def describe(self) -> dict:
        return {"backend": "openai", "model": self.model, "base_url": self.base_url}
