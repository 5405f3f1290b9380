"""The episodes' report, twice from the same facts: ``report.md`` and ``report.html``.

Per episode: the instruction, each step's options with their scores and the prediction
set, the question and the answer (or the action taken alone), the motion plans, plan and
task success, timings and the Meshcat recording; first the calibration used and a summary
table. ``report.html`` embeds each recording (an iframe of the self-contained HTML beside
it) and needs nothing but the directory it is in: it opens offline in any browser.
"""
from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

from calibration.atomic import atomic_write
from calibration.conformal import CalibrationArtifact
from planners.llm.grammar import render_action
from knowno_drake.episode import EpisodeResult

CALIBRATION = "the shipped records data/records/S-cal.jsonl"


@dataclass(frozen=True)
class Step:
    title: str
    options: list[tuple[str, str, str, bool]]  # (label, option, score, in the set), best first
    set_line: str
    said: list[str]  # asked and answered, or acted alone; then the outcome


@dataclass(frozen=True)
class Episode:
    title: str
    instruction: str
    steps: list[Step]
    notes: list[str]  # plans, end and success, positions, timings
    recording: str | None  # file name beside the report


def _yes(ok: bool) -> str:
    return "yes" if ok else "no"


def success(r: EpisodeResult, ok: bool) -> str:
    """yes/no, or "not judged" for a scene given without acceptable outcomes (``knowno run``)."""
    return _yes(ok) if r.task.acceptable else "not judged"


def _answer(resp, m) -> str:
    if resp.halt:
        return "halted"
    return render_action(resp.action, m.setting) + " (not listed)" if resp.action else f"{resp.label}: {m.options[resp.label]}"


def episode_facts(i: int, r: EpisodeResult, artifact: CalibrationArtifact) -> Episode:
    s, asked = r.task, {q.step: (q, resp) for q, resp in r.answers}
    steps = []
    for d in r.decisions:
        m = d.mcqa
        rows = [(k, m.options[k], f"{m.scores[k]:.3f}", k in d.prediction_set)
                for k in sorted(m.options, key=lambda k: -m.scores[k])]
        if d.asked:
            q, resp = asked[d.step]
            said = [f'Asked: "{q.question}"', f"Human answer: {_answer(resp, m)}"]
        else:
            said = [f"Acted alone: {render_action(d.action, m.setting)}"]
        steps.append(Step(f"Step {d.step + 1}. Options (prompt sha256 {m.prompt_sha256[:12]}):", rows,
                          f"Prediction set (score >= 1 - qhat = {1 - artifact.qhat:.3f}): "
                          f"[{', '.join(d.prediction_set)}]", said + [f"Step outcome: {d.outcome}"]))
    t = r.timings
    notes = [f"Motion plan for action {p.action_id}: {p.reason} (robot {p.robot}, solved in "
             f"{p.solve_time_s:.2f} s, {p.duration_s:.1f} s of motion)" for p in r.plans]
    notes += [f"Episode end: {r.finish_reason}. Plan success: {success(r, r.plan_success)}. "
              f"Task success (final physical state): {success(r, r.task_success)}.",
              "Final object positions (m): " + "; ".join(f"{o} {p}" for o, p in r.final_positions.items()),
              f"Timings: LLM {t['llm_s']:.1f} s, CP {t['cp_s'] * 1000:.2f} ms, planning {t['plan_s']:.1f} s, "
              f"waiting for the person {t['human_s']:.1f} s, simulation {t['sim_s']:.1f} s "
              f"({t['sim_time_s']:.1f} s simulated), total {t['total_s']:.1f} s."]
    return Episode(f"{i}. {s.id} ({s.setting}, {s.category})", s.instruction, steps, notes,
                   r.recording.name if r.recording else None)


def _calibration(artifacts: dict[str, CalibrationArtifact]) -> list[str]:
    return [f"{k}: n={a.n}, epsilon={a.epsilon:g}, delta={a.delta}, epsilon_hat={a.epsilon_hat:.4f}, "
            f"qhat={a.qhat:.4f}. {a.coverage_guarantee}" for k, a in artifacts.items()]


def _summary(results: list[EpisodeResult]) -> list[list[str]]:
    return [[str(i), r.task.id, _yes(r.asked), success(r, r.plan_success), success(r, r.task_success),
             f"{r.timings['total_s']:.1f}"] for i, r in enumerate(results, 1)]


SUMMARY_HEAD = ["#", "scenario", "asked", "plan success", "task success", "total s"]


def markdown(title: str, results: list[EpisodeResult], artifacts: dict[str, CalibrationArtifact]) -> str:
    def table(head, rows):
        return [f"| {' | '.join(head)} |", "|" + "---|" * len(head)] + [f"| {' | '.join(r)} |" for r in rows]
    lines = ["# KnowNo demo", "", f"{title} Calibration: {CALIBRATION}:", ""]
    lines += [f"- {c}" for c in _calibration(artifacts)] + [""] + table(SUMMARY_HEAD, _summary(results)) + [""]
    for i, r in enumerate(results, 1):
        e = episode_facts(i, r, artifacts[r.task.setting])
        lines += [f"## {e.title}", "", f"**Instruction:** {e.instruction}", ""]
        for st in e.steps:
            lines += [f"**{st.title}**", ""]
            lines += table(["label", "option", "score", "in set"],
                           [[k, o, sc, "yes" if inset else ""] for k, o, sc, inset in st.options])
            lines += ["", st.set_line, *st.said, ""]
        lines += e.notes
        if e.recording:
            lines.append(f"Recording: [{e.recording}]({e.recording}) (self-contained Meshcat HTML)")
        lines.append("")
    return "\n".join(lines)


_STYLE = """body { font: 15px system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; }
table { border-collapse: collapse; margin: .5em 0; } td, th { border: 1px solid #ccc; padding: 3px 8px; }
tr.inset { background: #fff3c4; } iframe { width: 100%; height: 480px; border: 1px solid #ccc; }
section { border-top: 2px solid #ddd; margin-top: 2em; }"""


def _table(head: list[str], rows: list[list[str]], marked: list[bool] | None = None) -> str:
    e = html.escape
    body = "".join(f"<tr{' class=inset' if marked and marked[i] else ''}>"
                   + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for i, row in enumerate(rows))
    return f"<table><tr>{''.join(f'<th>{e(h)}</th>' for h in head)}</tr>{body}</table>"


def page(title: str, results: list[EpisodeResult], artifacts: dict[str, CalibrationArtifact]) -> str:
    e = html.escape
    parts = [f"<h1>KnowNo demo</h1><p>{e(title)} Calibration: {e(CALIBRATION)}:</p><ul>",
             *(f"<li>{e(c)}</li>" for c in _calibration(artifacts)), "</ul>",
             _table(SUMMARY_HEAD, _summary(results))]
    for i, r in enumerate(results, 1):
        ep = episode_facts(i, r, artifacts[r.task.setting])
        parts += [f"<section><h2>{e(ep.title)}</h2><p><b>Instruction:</b> {e(ep.instruction)}</p>"]
        for st in ep.steps:
            parts += [f"<h3>{e(st.title)}</h3>",
                      _table(["label", "option", "score", "in set"],
                             [[k, o, sc, "yes" if inset else ""] for k, o, sc, inset in st.options],
                             [inset for *_, inset in st.options]),
                      *(f"<p>{e(line)}</p>" for line in [st.set_line, *st.said])]
        parts += [f"<p>{e(n)}</p>" for n in ep.notes]
        if ep.recording:
            src = e(ep.recording)
            parts.append(f'<p>Recording (<a href="{src}">open alone</a>):</p>'
                         f'<iframe src="{src}" title="{e(ep.title)}"></iframe>')
        parts.append("</section>")
    return (f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>KnowNo demo</title>"
            f"<style>{_STYLE}</style></head><body>{''.join(parts)}</body></html>\n")


REPORTS = ("report.md", "report.html")  # what write_reports writes in its directory


def write_reports(out: Path, title: str, results: list[EpisodeResult],
                  artifacts: dict[str, CalibrationArtifact]) -> None:
    """``out/report.md`` and ``out/report.html``."""
    for name, text in zip(REPORTS, (markdown(title, results, artifacts),
                                    page(title, results, artifacts))):
        with atomic_write(out / name) as f:
            f.write(text)
