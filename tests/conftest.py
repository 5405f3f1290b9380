"""What the test modules share: the embedded model loaded once per session, the success
judge's names (imported here only, so moving the judge is a one-line change), the CLI in
process and as a real process, a free port, artifact builders, collect's labeller without
the LLM, and ``require`` for tools CI must have."""
from __future__ import annotations

import json
import os
import random
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from calibration.conformal import CalibrationArtifact
from calibration.records import Record, Step
from knowno_drake import judge  # the success judge: state_satisfies, goal_reached, ...

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "examples" / "records.jsonl"
RECORDS = ROOT / "data" / "records"
REQUIRE_ALL = "KNOWNO_REQUIRE_ALL"  # set by .ci/run: a missing browser or tool fails the run

__all__ = ["judge", "ROOT", "EXAMPLE", "RECORDS", "require", "free_port", "knowno", "run_main",
           "make_artifact", "artifact_text", "fake_label", "collect_fake", "parsed_share"]


def require(available: bool, what: str) -> None:
    """Skip the calling test when ``what`` is missing, or fail it under KNOWNO_REQUIRE_ALL=1."""
    if available:
        return
    if os.environ.get(REQUIRE_ALL) == "1":
        pytest.fail(f"{what} ({REQUIRE_ALL}=1: required here)", pytrace=False)
    pytest.skip(what)


# --- the embedded model, once per session ------------------------------------------------

@pytest.fixture(scope="session")
def base_backend():
    """The bare Gemma 3 270M (``embedded-base``), the very instance in-process CLI calls get."""
    from planners.llm.backends import backend_config, backend_for

    return backend_for(backend_config("embedded-base"))


@pytest.fixture(scope="session")
def tuned_backend():
    """The shipped planner's model (``embedded``: the bare model with the shipped adapter)."""
    from planners.llm.backends import backend_config, backend_for

    return backend_for(backend_config("embedded"))


@pytest.fixture(scope="session")
def gguf_read_once():
    """transformers parses the packaged GGUF's metadata (its 262k-token vocabulary, about
    30 s) for the config and again for the weights, in every training run: here the one
    parsed reader serves them all (it is read-only, a memory map of the file)."""
    import gguf
    from planners.llm.backends import packaged_model_path

    model, parsed = os.path.realpath(packaged_model_path()), {}
    real = gguf.GGUFReader

    def reader(path, *args, **kw):
        if args or kw or os.path.realpath(path) != model:
            return real(path, *args, **kw)
        if model not in parsed:
            parsed[model] = real(path)
        return parsed[model]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(gguf, "GGUFReader", reader)
        yield


# --- the CLI --------------------------------------------------------------------------

def run_main(argv) -> int:
    """``knowno ARGV`` in this process (the loaded model is reused)."""
    from knowno_drake.cli import main

    return main([str(a) for a in argv])


def knowno(*args, env=None, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    """``knowno ARGS`` as a real process of this tree (exit status and stderr end to end)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "knowno_drake.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT, **kw)


def free_port() -> int:
    """A loopback port nothing listens on (bound and released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- artifacts and records ----------------------------------------------------------------

def make_artifact(qhat: float = 0.5, **kw) -> CalibrationArtifact:
    """A knowno artifact with threshold ``qhat`` (epsilon 0.2, no delta)."""
    fields = dict(qhat=qhat, epsilon=0.2, delta=None, epsilon_hat=0.2, n=10,
                  coverage_guarantee="fixed for the test", dataset_sha256="0" * 64,
                  created_by="test")
    return CalibrationArtifact(**{**fields, **kw})


def artifact_text(**changes) -> str:
    """An artifact's JSON with each field in ``changes`` replaced by its raw JSON text."""
    art = {"qhat": 0.8, "epsilon": 0.15, "delta": None, "epsilon_hat": 0.15, "n": 300,
           "method": "knowno", "coverage_guarantee": "g", "dataset_sha256": "0" * 64,
           "created_by": "test", "provenance": None}
    text = json.dumps({**art, **{k: "@@" + k for k in changes}})
    for k, raw in changes.items():
        text = text.replace(f'"@@{k}"', raw)
    return text


def fake_label(provenance: dict | None = None):
    """collect's ``label`` without the LLM: a one-step record (with ``provenance``)."""
    def label(job):
        step = Step(scores={"A": 0.7, "B": 0.3}, true=["A"])
        meta = {"setting": job.task.setting,
                **({} if provenance is None else {"provenance": provenance})}
        return Record(id=job.task.id, steps=[step], meta=meta).to_json_line()
    return label


def parsed_share(generate, parse, n: int) -> float:
    """The share of ``n`` fuzzed inputs, ``generate(random.Random(0))`` in turn, that
    ``parse`` (which checks what it parses) turns into something rather than None."""
    rng = random.Random(0)
    return sum(parse(generate(rng)) is not None for _ in range(n)) / n


def collect_fake(out: Path, label, n: int = 3, setting: str = "sorting") -> int:
    """collect the first ``n`` scenarios of ``setting`` at seed 0 into ``out`` with ``label``."""
    from knowno_drake.collect import collect
    from knowno_drake.executors import make_executor
    from knowno_drake.scenarios import sample

    return collect(sample(setting, n, 0), out, backend="embedded",
                   executor=make_executor("serial"), label=label)
