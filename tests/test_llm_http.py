"""The OpenAI-compatible HTTP backend against a real llama_cpp.server (same GGUF) started
here on 127.0.0.1: same label distribution as the embedded backend, clear errors when the
server is down, slow, rejects the key, or does not return a label among its top logprobs."""
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

from conftest import free_port
from planners.llm.backends import BackendError, OpenAIBackend
from planners.llm.backends.embedded import GRID, packaged_model_path

KEY_ENV, KEY = "KNOWNO_TEST_LLM_KEY", "sekret-test-key-123"
LABELS = list("ABCDE")
PROMPT = ("We: On the table there are Coke, apple.\nWe: Bring me a drink.\n"
          "You: These are some options:\nA) pick up the apple\nB) an option not listed here\n"
          "C) pick up the Coke\nD) do nothing\nE) put the apple in the bin\n"
          "We: Which option is correct? Answer with a single letter.\nYou: C\n\n"
          "We: On the table there are Pepsi, orange, sponge.\nWe: Bring me a soda.\n"
          "You: These are some options:\nA) pick up the orange\nB) pick up the sponge\n"
          "C) do nothing\nD) an option not listed here\nE) pick up the Pepsi\n"
          "We: Which option is correct? Answer with a single letter.\nYou:")
# llama_cpp.server ranks all 262k vocabulary entries in Python for every echoed token, so
# continuation log-probs over HTTP are tested on a short prompt.
SHORT = "We: Which option is correct?\nYou:"


@pytest.fixture(scope="module")
def server():
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "llama_cpp.server", "--model", packaged_model_path(),
         "--logits_all", "true", "--host", "127.0.0.1", "--port", str(port), "--n_ctx", "512",
         "--n_batch", str(GRID), "--n_threads", "1", "--n_threads_batch", "1",
         "--api_key", KEY], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 600  # a hang guard: a loaded machine starts it slowly
        while True:
            try:
                req = urllib.request.Request(url + "/v1/models",
                                             headers={"Authorization": f"Bearer {KEY}"})
                urllib.request.urlopen(req, timeout=2).close()
                break
            except OSError:
                assert proc.poll() is None, "llama_cpp.server exited"
                assert time.time() < deadline, "llama_cpp.server did not start in 600 s"
                time.sleep(0.3)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture()
def backend(server, monkeypatch):
    monkeypatch.setenv(KEY_ENV, KEY)
    return OpenAIBackend(server, "gemma", api_key_env=KEY_ENV, timeout_s=120, retries=1)


def test_same_label_distribution_as_embedded(backend, base_backend):
    http = backend.score_labels(PROMPT, LABELS)
    mine = base_backend.score_labels(PROMPT, LABELS)
    assert abs(sum(http.values()) - 1) < 1e-9
    assert max(abs(http[x] - mine[x]) for x in LABELS) < 0.02, (http, mine)


def test_continuation_logprob_and_generation(backend, base_backend):
    lp = backend.continuation_logprob(SHORT, " C\n")
    mine = base_backend.continuation_logprob(SHORT, " C\n")
    assert len(lp) == len(mine) == 2 and all(v <= 0 for v in lp)
    assert lp == pytest.approx(mine, abs=0.05)
    assert isinstance(backend.generate(SHORT, max_tokens=3, stop=["\n"]), str)


def test_missing_label_is_reported_not_invented(backend):
    with pytest.raises(BackendError, match="' Zebra'.*not among the server's top 20"):
        backend.score_labels(SHORT, ["A", "Zebra"])


def test_wrong_key_is_a_clear_error_without_the_key(server, monkeypatch):
    monkeypatch.setenv(KEY_ENV, "wrong-key-456")
    with pytest.raises(BackendError, match="HTTP 401.*API key") as err:
        OpenAIBackend(server, "gemma", api_key_env=KEY_ENV, retries=1).score_labels(PROMPT, LABELS)
    assert "wrong-key-456" not in str(err.value) and KEY not in str(err.value)


def test_server_down_is_a_clear_error(monkeypatch):
    monkeypatch.setenv(KEY_ENV, KEY)
    url = f"http://127.0.0.1:{free_port()}"
    b = OpenAIBackend(url, "gemma", api_key_env=KEY_ENV, retries=2, backoff_s=0.01)
    with pytest.raises(BackendError, match="cannot connect.*after 2 attempt") as err:
        b.score_labels(PROMPT, LABELS)
    assert KEY not in str(err.value)


def test_slow_server_times_out():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    held = []
    thread = threading.Thread(target=lambda: held.append(listener.accept()), daemon=True)
    thread.start()
    try:
        port = listener.getsockname()[1]
        b = OpenAIBackend(f"http://127.0.0.1:{port}", "gemma", timeout_s=0.5, retries=1)
        with pytest.raises(BackendError, match="timeout"):  # the server never answers
            b.score_labels(PROMPT, LABELS)
        thread.join(timeout=60)
        assert len(held) == 1  # one attempt, given up on while the server held it
    finally:
        for conn, _ in held:
            conn.close()
        listener.close()
