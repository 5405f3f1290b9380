"""``knowno score``: next-token label probabilities of one prompt file, with the latency."""
from __future__ import annotations

import argparse
import json
import math
import time

from calibration.atomic import read_text
from calibration.errors import InputError, describe_validation
from knowno_drake.commands import args as argtypes


def add_backend_args(p: argparse.ArgumentParser) -> None:
    """The options choosing the LLM backend (shared by ``score`` and ``mcqa``)."""
    g = p.add_argument_group("LLM backend")
    g.add_argument("--backend", choices=("embedded", "embedded-base", "openai"),
                   default="embedded",
                   help="embedded: llama.cpp in process with the shipped fine-tuned adapter; "
                   "embedded-base: the bare model; openai: an OpenAI-compatible server")
    g.add_argument("--model-path", default=None,
                   help="GGUF file for the embedded backend (default: the packaged Gemma 3 270M)")
    g.add_argument("--adapter-path", default=None,
                   help="LoRA adapter (GGUF) for --backend embedded (default: the shipped one)")
    g.add_argument("--n-threads", type=argtypes.threads, default=1, help="CPU threads of the embedded backend (1 is fastest for the 270M model: thread barriers dominate, and collapse under any other load)")
    g.add_argument("--base-url", default=None,
                   help="server URL for --backend openai, e.g. http://127.0.0.1:8000")
    g.add_argument("--model", default=None, help="model name for --backend openai")
    g.add_argument("--api-key-env", default="OPENAI_API_KEY",
                   help="environment variable holding the API key (the key is never printed)")
    g.add_argument("--timeout", type=argtypes.timeout, default=30,
                   help="--backend openai: total deadline of each request to the server, "
                   f"retries included, seconds (at most {argtypes.TIMEOUT_MAX_S:g})")


def backend_from_args(args):
    """The backend the ``add_backend_args`` options describe (InputError when incomplete)."""
    from pydantic import ValidationError

    from planners.llm.backends import BackendConfig, make_backend

    try:
        config = BackendConfig(kind=args.backend, model_path=args.model_path,
                               adapter_path=args.adapter_path,
                               n_threads=args.n_threads, base_url=args.base_url,
                               model=args.model, api_key_env=args.api_key_env,
                               timeout_s=args.timeout)
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, field=field or "backend") from None
    return make_backend(config)


def register(sub) -> None:
    p = sub.add_parser(
        "score", help="score the labels of one MCQA prompt with an LLM",
        description="Print the LLM's next-token probabilities of the labels (' A', ' B', ...) "
        "after the prompt in a file, normalised over the labels, as JSON "
        '{"scores": {...}, "latency_s": ...}.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--prompt-file", required=True,
                   help="text file with the prompt; it should end with 'You:'")
    p.add_argument("--labels", type=argtypes.names, default="A,B,C,D,E",
                   help="comma-separated labels to score, each once")
    add_backend_args(p)
    p.set_defaults(run=run)


def run(args) -> int:
    labels = args.labels
    prompt = read_text(args.prompt_file, "prompt file")
    if not prompt.strip():
        raise InputError("the prompt file is empty", path=args.prompt_file)
    backend = backend_from_args(args)
    t0 = time.perf_counter()
    scores = backend.score_labels(prompt, labels)
    latency = time.perf_counter() - t0
    if not all(isinstance(p, float) and math.isfinite(p) for p in scores.values()):
        from planners.llm.backends import BackendError

        raise BackendError(f"the backend's label probabilities are not finite: {scores}")
    # allow_nan=False: never "NaN" in what must be JSON
    print(json.dumps({"scores": scores, "latency_s": round(latency, 4)}, allow_nan=False))
    return 0
