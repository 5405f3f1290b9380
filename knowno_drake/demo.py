"""``knowno demo``: a few KnowNo episodes through the stations' physics, with a report.

The embedded model's calibration lives in ``data/calibration/``: per setting a record file
(MCQA on scenarios sampled from the setting, labelled by their acceptable sets) and the
artifact fitted on it, plus ``manifest.json`` naming the model's SHA-256. The demo refuses a
calibration made for another model. ``knowno demo --calibrate`` regenerates all of it.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from calibration.atomic import atomic_write
from calibration.conformal import CalibrationArtifact, ConformalCalibrator
from calibration.errors import InputError
from calibration.records import Record, dataset_sha256, load_records
from knowno_drake.collect import scenario_seed
from knowno_drake.episode import EpisodeResult, backend_mcqa, run_episode
from knowno_drake.human import acceptable_labels
from knowno_drake.scenarios import get_setting, sample
from knowno_drake.scenarios.base import Scenario
from planners.llm.grammar import render_action

CALIBRATION_DIR = Path(__file__).resolve().parent.parent / "data" / "calibration"
CALIBRATE_COMMAND = "knowno demo --calibrate"
SETTINGS = ("tabletop", "bimanual")
EPSILON = 0.6
CALIBRATION_N = 12
CALIBRATION_SEED = 0

# The demo's episodes: (setting, sampler seed, index, episode seed). Held out from the
# calibration draws (seed 0), from the same distributions; the episode seed also seeds MCQA.
DEMO_EPISODES = (("bimanual", 7, 0, 2), ("bimanual", 7, 2, 2), ("tabletop", 7, 0, 1))


def demo_scenarios() -> list[tuple[Scenario, int]]:
    """The demo's scenarios with their episode seeds."""
    return [(sample(setting, index + 1, seed)[index], episode_seed)
            for setting, seed, index, episode_seed in DEMO_EPISODES]


def _manifest_path(directory: Path) -> Path:
    return directory / "manifest.json"


def collect_records(backend, setting: str, n: int, seed: int, progress: Callable = lambda n=1: None) -> list[Record]:
    """MCQA scores of ``n`` sampled single-step scenarios, labelled from their acceptable sets."""
    module, mcqa, records = get_setting(setting), backend_mcqa(backend), []
    for s in sample(setting, n, seed):
        result = mcqa(setting=setting, objects=list(s.objects), instruction=s.instruction,
                      places=list(s.places or module.PLACES), seed=scenario_seed(seed, s.id))
        true = acceptable_labels(result.actions, result.not_listed, module.acceptable_at(s, ()))
        records.append(Record.model_validate({"id": s.id, "steps": [result.to_step(true)], "meta": {
            "setting": setting, "category": s.category, "prompt_sha256": [result.prompt_sha256]}}))
        progress()
    return records


def calibrate(backend, model_sha256: str, *, directory: Path = CALIBRATION_DIR, n: int = CALIBRATION_N,
              epsilon: float = EPSILON, progress: Callable = lambda n=1: None) -> dict:
    """Collect, calibrate and store every demo setting's records and artifact; the manifest."""
    manifest = {"model_sha256": model_sha256, "epsilon": epsilon, "n": n, "seed": CALIBRATION_SEED,
                "regenerate": CALIBRATE_COMMAND, "settings": {}}
    for setting in SETTINGS:
        records = collect_records(backend, setting, n, CALIBRATION_SEED, progress)
        with atomic_write(directory / f"{setting}.jsonl") as f:
            f.writelines(r.to_json_line() + "\n" for r in records)
        ConformalCalibrator(epsilon).fit(records).save(directory / f"{setting}.artifact.json")
        manifest["settings"][setting] = {"records": f"{setting}.jsonl", "artifact": f"{setting}.artifact.json"}
    with atomic_write(_manifest_path(directory)) as f:
        f.write(json.dumps(manifest, indent=2) + "\n")
    return manifest


def load_calibration(model_sha256: str, directory: Path = CALIBRATION_DIR,
                     epsilon: float | None = None) -> dict[str, CalibrationArtifact]:
    """The stored artifacts, checked against the model's hash and their record files; with
    ``epsilon``, refitted on the stored records at that level instead."""
    path = _manifest_path(directory)
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise InputError(f"no usable calibration manifest ({e}); run '{CALIBRATE_COMMAND}'", path=str(path)) from None
    if manifest.get("model_sha256") != model_sha256:
        raise InputError(f"calibrated for model {manifest.get('model_sha256')!r}, but the model is "
                         f"{model_sha256!r}; run '{CALIBRATE_COMMAND}'", path=str(path), field="model_sha256")
    artifacts = {}
    for setting in SETTINGS:
        entry = manifest.get("settings", {}).get(setting)
        if entry is None:
            raise InputError(f"no calibration for {setting!r}; run '{CALIBRATE_COMMAND}'", path=str(path),
                             field="settings")
        artifact = CalibrationArtifact.load(directory / entry["artifact"])
        records = load_records(directory / entry["records"])
        if artifact.dataset_sha256 != dataset_sha256(records):
            raise InputError(f"the artifact was not fitted on {entry['records']}; run '{CALIBRATE_COMMAND}'",
                             path=str(directory / entry["artifact"]), field="dataset_sha256")
        artifacts[setting] = artifact if epsilon is None else ConformalCalibrator(epsilon).fit(records)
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
    lines = ["# KnowNo demo", "", "Calibration (embedded model):", ""]
    lines += [f"- {k}: epsilon={a.epsilon:g}, n={a.n}, qhat={a.qhat:.4f}. {a.coverage_guarantee}"
              for k, a in artifacts.items()]
    lines += ["", "| # | scenario | asked | plan success | task success | total s |", "|---|---|---|---|---|---|"]
    lines += [f"| {i} | {r.scenario.id} | {_yes(r.asked)} | {_yes(r.plan_success)} | {_yes(r.task_success)} | "
              f"{r.timings['total_s']:.1f} |" for i, r in enumerate(results, 1)]
    lines.append("")
    for i, r in enumerate(results, 1):
        lines += _episode_section(i, r, artifacts[r.scenario.setting])
    with atomic_write(path) as f:
        f.write("\n".join(lines))
