"""The embedded llama.cpp backend on the real Gemma 3 270M GGUF: label scores equal a direct
llama.cpp evaluation, the cached prefix gives the same numbers, sampling is seeded."""
import json
import math

import numpy as np
import pytest
from llama_cpp import Llama

from planners.llm.backends.embedded import GRID
from planners.llm.backends import (BackendConfig, BackendError, EmbeddedBackend, make_backend,
                                   model_sha256, packaged_model_path)

LABELS = list("ABCDE")
PREFIX = ("We: You are a robot in a kitchen.\n\nWe: On the table there are Coke, apple.\n"
          "We: Bring me a drink.\nYou: These are some options:\nA) pick up the apple\n"
          "B) pick up the Coke\nC) an option not listed here\n"
          "We: Which option is correct? Answer with a single letter.\nYou: B\n\n")
PROMPT = PREFIX + ("We: On the table there are Pepsi, orange, sponge.\nWe: Bring me a soda.\n"
                   "You: These are some options:\nA) pick up the orange\nB) pick up the sponge\n"
                   "C) pick up the Pepsi\nD) an option not listed here\nE) do nothing\n"
                   "We: Which option is correct? Answer with a single letter.\nYou:")


def test_scores_equal_a_direct_llama_cpp_evaluation(base_backend):
    # llama.cpp's logits depend on the batch split; Llama.eval with n_batch=GRID runs the
    # same batches as the backend's fixed grid, so the numbers must agree.
    llm = Llama(model_path=packaged_model_path(), n_ctx=512, n_batch=GRID, n_threads=1,
                logits_all=False, verbose=False)
    tokens = llm.tokenize(PROMPT.encode(), add_bos=True)
    llm.eval(tokens)
    logits = np.ctypeslib.as_array(llm._ctx.get_logits(), shape=(llm.n_vocab(),)).astype(float)
    ids = [llm.tokenize(f" {x}".encode(), add_bos=False)[0] for x in LABELS]
    direct = np.exp(logits[ids] - logits[ids].max())
    direct /= direct.sum()
    scores = base_backend.score_labels(PROMPT, LABELS)
    assert list(scores) == LABELS and math.isclose(sum(scores.values()), 1, abs_tol=1e-9)
    assert np.allclose([scores[x] for x in LABELS], direct, atol=1e-6)


def test_cached_prefix_equals_uncached(base_backend):
    base_backend.reset()
    uncached = base_backend.score_labels(PROMPT, LABELS)
    before = base_backend.decoded_tokens
    base_backend.cache_prefix(PREFIX)
    base_backend.score_labels(PREFIX + "We: unrelated text", LABELS)  # moves the KV cache away
    cached_start = base_backend.decoded_tokens
    cached = base_backend.score_labels(PROMPT, LABELS)
    n_prefix, n_all = len(base_backend.tokenize(PREFIX)), len(base_backend.tokenize(PROMPT))
    assert base_backend.decoded_tokens - cached_start < n_all - n_prefix + GRID  # only the suffix ran
    assert cached_start > before
    assert max(abs(cached[x] - uncached[x]) for x in LABELS) < 1e-4


def test_continuation_logprob_matches_label_logprob(base_backend):
    one = base_backend.continuation_logprob(PROMPT, " C")
    assert len(one) == 1
    assert one[0] == pytest.approx(base_backend.label_logprobs(PROMPT, ["C"])["C"], abs=1e-6)
    many = base_backend.continuation_logprob(PROMPT, " C\n\nWe:")
    assert len(many) >= 3 and many[0] == pytest.approx(one[0], abs=1e-4)
    assert all(v <= 0 for v in many)


def test_generation_is_deterministic_with_a_seed(base_backend):
    prompt = PREFIX + "We: On the table there are Sprite, banana.\nWe: Bring me a fruit.\nYou:"
    a = base_backend.generate(prompt, max_tokens=6, temperature=1.0, seed=7)
    b = base_backend.generate(prompt, max_tokens=6, temperature=1.0, seed=7)
    greedy = base_backend.generate(prompt, max_tokens=6, temperature=0.0, stop=["\n"])
    assert a == b and isinstance(a, str)
    assert greedy == base_backend.generate(prompt, max_tokens=6, temperature=0.0, stop=["\n"])
    assert "\n" not in greedy


def test_bad_inputs_are_clear_errors(base_backend, tmp_path):
    with pytest.raises(BackendError, match="not a single token"):
        base_backend.score_labels(PROMPT, ["A", "zebra crossing"])
    with pytest.raises(BackendError, match="model file not found"):
        EmbeddedBackend(model_path=str(tmp_path / "missing.gguf"))
    bad = tmp_path / "bad.gguf"
    bad.write_bytes(b"not a gguf")
    with pytest.raises(BackendError, match="cannot load model"):
        EmbeddedBackend(model_path=str(bad))
    with pytest.raises(ValueError, match="base_url and model"):
        BackendConfig(kind="openai")


def test_config_and_model_hash(base_backend):
    other = make_backend(BackendConfig(kind="openai", base_url="http://127.0.0.1:9", model="m"))
    assert other.describe()["backend"] == "openai"
    sha = model_sha256()
    assert len(sha) == 64 and sha == model_sha256(packaged_model_path())
    assert base_backend.describe()["model_sha256"] == sha


def test_score_command(tmp_path, capsys):
    from knowno_drake.cli import main

    prompt = tmp_path / "prompt.txt"
    prompt.write_text(PROMPT)
    assert main(["score", "--prompt-file", str(prompt), "--labels", "A,B,C", "--n-threads", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["scores"]) == {"A", "B", "C"} and out["latency_s"] >= 0
    assert abs(sum(out["scores"].values()) - 1) < 1e-9
    assert main(["score", "--prompt-file", str(tmp_path / "missing.txt")]) == 2
    assert "missing.txt" in capsys.readouterr().err
    assert main(["score", "--prompt-file", str(prompt), "--labels", "A,,B"]) == 2
    assert main(["score", "--prompt-file", str(prompt), "--backend", "openai"]) == 2
    assert "base_url and model" in capsys.readouterr().err
