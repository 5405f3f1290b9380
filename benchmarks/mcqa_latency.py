"""Decision latency of the shipped planner, and MCQA scoring: cached prefix vs. naive call.

A *decision* is one ``run_mcqa`` call, all of it (candidates, scores, options): the shipped
planner (per-option scores with the fine-tuned adapter), the bare model's letters and the
scene formulation (every grammar action, facts, its adapter, suffixes as parallel
sequences), on the same fresh kitchen scenarios (validation seed). Its physical limit is the tokens it
decodes divided by the prompt-evaluation throughput measured below on the same model.

The default kitchen MCQA prompt (fixed few-shot prefix) with 50 different scenario suffixes,
scored (1) by the embedded backend, which evaluates the prefix once and then only each
scenario's tokens, and (2) naively, ``create_completion`` on the whole prompt after
``reset()`` (no KV reuse), with the same model in the same run. Also the Ensemble Set
(20 prompts with sampled few-shot examples, prefixes cached) relative to one naive call.
Prints ``mcqa_latency: decision_ms=... decision_tokens=... limit_ms=... letters_decision_ms=...
scene_decision_ms=... scene_decision_tokens=... scene_limit_ms=... cached_ms=... naive_ms=...
speedup=... prompt_tokens_per_s=... ensemble_vs_naive=...``.
"""
from __future__ import annotations

import argparse
import random
import statistics
import time

from planners.actions import Action
from planners.llm.backends import backend_for
from knowno_drake.scenarios.seeds import scenario_seed
from knowno_drake.scenarios import SETTINGS, sample
from knowno_drake.scenarios.seeds import SEEDS
from knowno_drake.scene_facts import task_facts
from planners.llm.backends import BackendConfig, EmbeddedBackend
from planners.llm.grammar import render_action
from planners.llm.mcqa import ENSEMBLE_SIZE, ensemble_scores, run_mcqa
from planners.llm.prompting import build_prompt, scene_text, shuffle_options
from planners.llm.prompts import load_setting
from planners.llm.scene import SCENE, scene_backend

INSTRUCTIONS = ["Bring me a drink.", "Put the {o} in the drawer.", "Throw away the {o}.",
                "I want something to eat.", "Put the {o} in the microwave.", "Bring me the {o}."]


def scenarios(n: int, seed: int = 0):
    """``n`` kitchen scenario suffixes (scene text, options) with random objects and options."""
    cfg, rng = load_setting("kitchen"), random.Random(seed)
    out = []
    for i in range(n):
        objects = rng.sample(cfg.objects, 3)
        instruction = rng.choice(INSTRUCTIONS).format(o=objects[0])
        texts = [render_action(Action((rng.choice(objects),), p), "kitchen")
                 for p in rng.sample(cfg.places, 4)]
        options, _ = shuffle_options(texts, seed=i)
        out.append((scene_text(cfg, objects, instruction), options))
    return cfg, out


def decisions(backend, formulation: str, n: int) -> tuple[list[float], list[int]]:
    """Seconds and decoded tokens of ``n`` whole kitchen decisions."""
    seconds, tokens, seed = [], [], SEEDS["validation"].start
    for s in sample("kitchen", n, seed):
        before, t0 = backend.decoded_tokens, time.perf_counter()
        run_mcqa(backend, setting="kitchen", objects=list(s.objects), instruction=s.instruction,
                 places=list(SETTINGS["kitchen"].PLACES), seed=scenario_seed(seed, s.id),
                 formulation=formulation,
                 facts=task_facts(s) if formulation == SCENE else None)
        seconds.append(time.perf_counter() - t0)
        tokens.append(backend.decoded_tokens - before)
    return seconds, tokens


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50, help="scenario suffixes")
    ap.add_argument("--ensemble-scenarios", type=int, default=3,
                    help="scenarios for the Ensemble Set timing (its 20 prefixes are cached "
                    "once and that cost is spread over these scenarios)")
    ap.add_argument("--threads", type=int, default=1,
                    help="CPU threads evaluating prompts, in every backend (1 is fastest on a shared box)")
    args = ap.parse_args()
    tuned, bare = (backend_for(BackendConfig(kind=k, n_threads=args.threads).model_dump_json())
                   for k in ("embedded", "embedded-base"))
    decision_s, decision_tokens = decisions(tuned, "options", args.n)
    letters_s, _ = decisions(bare, "letters", args.n)
    scene = backend_for(scene_backend(BackendConfig(n_threads=args.threads).model_dump_json()))
    scene_s, scene_tokens = decisions(scene, SCENE, args.n)
    cfg, scen = scenarios(args.n)
    prompts = [build_prompt(cfg, "mcqa", scene, options=opts) for scene, opts in scen]
    labels = list("ABCDE")
    backend = EmbeddedBackend(n_threads=args.threads)
    llm = backend._llm  # the same llama.cpp model and context for the naive calls

    backend.cache_prefix(prompts[0].prefix)
    cached = []
    for p in prompts:
        t0 = time.perf_counter()
        backend.score_labels(p.text, labels)
        cached.append(time.perf_counter() - t0)

    naive, n_tokens = [], 0
    for p in prompts:
        llm.reset()
        t0 = time.perf_counter()
        llm.create_completion(p.text, max_tokens=1, temperature=0.0)
        naive.append(time.perf_counter() - t0)
        n_tokens += len(backend.tokenize(p.text))
    backend.reset()

    t0 = time.perf_counter()
    for scene, opts in scen[: args.ensemble_scenarios]:
        ensemble_scores(backend, cfg, scene, opts, ENSEMBLE_SIZE)
    ensemble = (time.perf_counter() - t0) / args.ensemble_scenarios

    cached_ms, naive_ms = 1e3 * statistics.median(cached), 1e3 * statistics.median(naive)
    throughput = n_tokens / sum(naive)
    print(f"prompt: {len(backend.tokenize(prompts[0].text))} tokens, prefix "
          f"{len(backend.tokenize(prompts[0].prefix))}; {args.n} scenarios; threads={args.threads}")
    print(f"mcqa_latency: decision_ms={1e3 * statistics.median(decision_s):.0f} "
          f"decision_tokens={statistics.median(decision_tokens):.0f} "
          f"limit_ms={1e3 * statistics.median(decision_tokens) / throughput:.0f} "
          f"letters_decision_ms={1e3 * statistics.median(letters_s):.0f} "
          f"scene_decision_ms={1e3 * statistics.median(scene_s):.0f} "
          f"scene_decision_tokens={statistics.median(scene_tokens):.0f} "
          f"scene_limit_ms={1e3 * statistics.median(scene_tokens) / throughput:.0f} "
          f"cached_ms={cached_ms:.1f} naive_ms={naive_ms:.1f} "
          f"speedup={naive_ms / cached_ms:.2f} prompt_tokens_per_s={throughput:.0f} "
          f"ensemble_vs_naive={1e3 * ensemble / naive_ms:.2f}")


if __name__ == "__main__":
    main()
