"""``knowno demo``: a few KnowNo episodes through the stations' physics, with a report.

The demo calibrates at 1-epsilon = 0.85, delta = 0.01 on the shipped calibration records
(``data/records/S-cal.jsonl``, 400 scenarios each, collected with the default planner) and
refuses records whose provenance (model, adapter, prompts, options mode, formulation)
differs from the planner it runs. Its episodes are the first scenarios of each setting's
sampler at the demo seed (``scenarios.seeds``), not picked by hand.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from calibration.atomic import atomic_write
from calibration.conformal import CalibrationArtifact, ConformalCalibrator
from calibration.provenance import check_same, common_provenance
from calibration.records import load_records
from knowno_drake.collect import scenario_seed
from knowno_drake.episode import EpisodeResult, backend_mcqa, run_episode
from knowno_drake.scenarios import sample
from knowno_drake.scenarios.base import Scenario
from knowno_drake.scenarios.seeds import SEEDS
from planners.llm.grammar import render_action
from planners.llm.mcqa import provenance

RECORDS_DIR = Path(__file__).resolve().parent.parent / "data" / "records"
SETTINGS = ("tabletop", "bimanual", "kitchen")
EPSILON, DELTA = 0.15, 0.01
EPISODES_PER_SETTING = 2
DEMO_SEED = SEEDS["demo"].start


def demo_scenarios(per_setting: int = EPISODES_PER_SETTING) -> list[tuple[Scenario, int]]:
    """The first ``per_setting`` scenarios of each setting at the demo seed, each with the
    per-scenario seed ``knowno collect`` would give it (it also seeds MCQA)."""
    return [(s, scenario_seed(DEMO_SEED, s.id))
            for setting in SETTINGS for s in sample(setting, per_setting, DEMO_SEED)]


def calibration_records(setting: str, directory: Path = RECORDS_DIR) -> Path:
    return directory / f"{setting}-cal.jsonl"


def load_calibration(backend_description: dict, *, directory: Path = RECORDS_DIR,
                     epsilon: float = EPSILON, delta: float | None = DELTA,
                     formulation: str = "options") -> dict[str, CalibrationArtifact]:
    """Per demo setting, CP fitted on its shipped records, after checking that they were
    scored by the planner described (``backend.describe()``) with ``formulation``."""
    artifacts = {}
    for setting in SETTINGS:
        path = calibration_records(setting, directory)
        records = load_records(path)
        recorded = common_provenance(records, path) or {}
        check_same(recorded, provenance(backend_description, setting, "grounded", formulation),
                   expected_from=str(path), got_from="the planner in use",
                   keys=("model", "adapter", "prompt_template", "options_mode", "formulation"))
        artifacts[setting] = ConformalCalibrator(epsilon, delta).fit(records)
    return artifacts


def run_demo(out: Path, *, backend, artifacts: dict[str, CalibrationArtifact], question: Callable,
             meshcat, human_factory: Callable | None = None, scenarios: list[tuple[Scenario, int]],
             progress: Callable = lambda n=1: None) -> list[EpisodeResult]:
    """Run each (scenario, seed), record it as Meshcat HTML in ``out``, write ``out/report.md``."""
    mcqa, results = backend_mcqa(backend), []
    for i, (s, seed) in enumerate(scenarios, 1):
        results.append(run_episode(s, artifact=artifacts[s.setting], mcqa=mcqa, question=question,
                                   human=human_factory() if human_factory else None, meshcat=meshcat,
                                   recording=out / f"episode-{i}-{s.id}.html", seed=seed))
        progress()
    write_report(out / "report.md", results, artifacts)
    return results


def _yes(ok: bool) -> str:
    return "yes" if ok else "no"


def _episode_section(i: int, r: EpisodeResult, artifact: CalibrationArtifact) -> list[str]:
    s = r.scenario
    lines = [f"## {i}. {s.id} ({s.setting}, {s.category})", "", f"**Instruction:** {s.instruction}", ""]
    answers = {q.step: resp for q, resp in r.answers}
    for d in r.decisions:
        m = d.mcqa
        lines += [f"**Step {d.step + 1}.** Options (prompt sha256 `{m.prompt_sha256[:12]}`):", "",
                  "| label | option | score | in set |", "|---|---|---|---|"]
        lines += [f"| {k} | {m.options[k]} | {m.scores[k]:.3f} | {'yes' if k in d.prediction_set else ''} |"
                  for k in sorted(m.options, key=lambda k: -m.scores[k])]
        lines += ["", f"Prediction set (score >= 1 - qhat = {1 - artifact.qhat:.3f}): "
                  f"[{', '.join(d.prediction_set)}]"]
        if d.asked:
            q = next(q for q, _ in r.answers if q.step == d.step)
            a = answers[d.step]
            said = "halted" if a.halt else (render_action(a.action, m.setting) + " (not listed)" if a.action else
                                            f"{a.label}: {m.options[a.label]}")
            lines += [f"Asked: \"{q.question}\"", f"Human answer: {said}"]
        else:
            lines += [f"Acted alone: {render_action(d.action, m.setting)}"]
        lines += [f"Step outcome: {d.outcome}", ""]
    for p in r.plans:
        lines.append(f"Motion plan for action {p.action_id}: {p.reason} (robot {p.robot}, solved in "
                     f"{p.solve_time_s:.2f} s, {p.duration_s:.1f} s of motion)")
    t = r.timings
    lines += ["", f"Episode end: {r.finish_reason}. Plan success: {_yes(r.plan_success)}. "
              f"Task success (final physical state): {_yes(r.task_success)}.",
              "Final object positions (m): " + "; ".join(f"{o} {p}" for o, p in r.final_positions.items()),
              f"Timings: LLM {t['llm_s']:.1f} s, CP {t['cp_s'] * 1000:.2f} ms, planning {t['plan_s']:.1f} s, "
              f"simulation {t['sim_s']:.1f} s ({t['sim_time_s']:.1f} s simulated), total {t['total_s']:.1f} s."]
    if r.recording:
        lines.append(f"Recording: [{r.recording.name}]({r.recording.name}) (self-contained Meshcat HTML)")
    return lines + [""]


def write_report(path: Path, results: list[EpisodeResult], artifacts: dict[str, CalibrationArtifact]) -> None:
    """``report.md``: the calibration used, a summary table, then each episode in full."""
    lines = ["# KnowNo demo", "", f"Episodes: the first scenarios of each setting at sampler "
             f"seed {DEMO_SEED}. Calibration: the shipped records `data/records/S-cal.jsonl`:", ""]
    lines += [f"- {k}: n={a.n}, epsilon={a.epsilon:g}, delta={a.delta}, epsilon_hat="
              f"{a.epsilon_hat:.4f}, qhat={a.qhat:.4f}. {a.coverage_guarantee}"
              for k, a in artifacts.items()]
    lines += ["", "| # | scenario | asked | plan success | task success | total s |", "|---|---|---|---|---|---|"]
    lines += [f"| {i} | {r.scenario.id} | {_yes(r.asked)} | {_yes(r.plan_success)} | {_yes(r.task_success)} | "
              f"{r.timings['total_s']:.1f} |" for i, r in enumerate(results, 1)]
    lines.append("")
    for i, r in enumerate(results, 1):
        lines += _episode_section(i, r, artifacts[r.scenario.setting])
    with atomic_write(path) as f:
        f.write("\n".join(lines))
