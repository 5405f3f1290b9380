"""Wall time of one KnowNo episode (the demo's first), split into LLM, CP, planning and
simulation, against a baseline in the same run: the same episode replayed with the LLM's
answer cached (so it costs planning and physics only).

Prints ``episode: llm_s=... cp_s=... plan_s=... sim_s=... total_s=... replay_total_s=...
llm_over_replay=... sim_rtf=...``.
"""
from __future__ import annotations

import functools

from planners.llm.questions import help_question
from planners.llm.backends import backend_config, backend_for
from knowno_drake.demo import demo_scenarios, load_calibration
from knowno_drake.planner_system import backend_mcqa
from knowno_drake.episode import run_episode


def main() -> None:
    scenario, seed = demo_scenarios()[0]
    backend = backend_for(backend_config("embedded"))
    artifact = load_calibration(backend.describe())[scenario.setting]
    results, llm = [], backend_mcqa(backend)

    @functools.cache
    def cached(**kw):
        return llm(**kw)

    def mcqa(*, objects, places, history, **kw):  # hashable arguments for the cache
        return cached(objects=tuple(objects), places=tuple(places), history=tuple(history), **kw)

    for _ in range(2):  # the first run calls the LLM; the replay reuses its answer
        results.append(run_episode(scenario, artifact=artifact, mcqa=mcqa, question=help_question,
                                   seed=seed).timings)
    t, replay = results
    print(f"{scenario.id}: " + ", ".join(f"{k}={v:.3f}" for k, v in t.items()))
    print(f"episode: llm_s={t['llm_s']:.2f} cp_s={t['cp_s']:.5f} plan_s={t['plan_s']:.2f} "
          f"sim_s={t['sim_s']:.2f} total_s={t['total_s']:.2f} replay_total_s={replay['total_s']:.2f} "
          f"llm_over_replay={t['total_s'] / replay['total_s']:.2f} sim_rtf={t['sim_time_s'] / t['sim_s']:.2f}")


if __name__ == "__main__":
    main()
