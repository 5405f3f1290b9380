"""knowno evaluate: the same numbers on every executor, resumable, clear errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from calibration.errors import InputError
from calibration.registry import METHODS
from calibration.records import Record, Step
from calibration.synthetic import synthetic_records
from conftest import RECORDS
from knowno_drake.cli import main
from knowno_drake.evaluate import evaluate
from knowno_drake.executors import make_executor

KEYS = ("task_success", "plan_success", "set_size", "help_rate", "help_rate_trial", "deviation")


def _noisy(scores: dict, rng, scale: float) -> dict:
    v = np.array(list(scores.values())) * np.exp(rng.normal(0, scale, len(scores)))
    return dict(zip(scores, (v / v.sum()).tolist()))


def baseline_records(n: int, seed: int, steps: int = 1) -> list[Record]:
    """Synthetic records carrying every baseline's field, derived from the scores."""
    rng = np.random.default_rng(seed)
    out = []
    for r in synthetic_records(n, steps=steps, seed=seed, multi_label=True):
        new_steps = []
        for s in r.steps:
            ranked = sorted(s.scores, key=lambda y: -s.scores[y])
            top = ranked[0]
            new_steps.append(Step(
                scores=s.scores, true=s.true, not_listed=s.not_listed,
                ensemble=_noisy(s.scores, rng, 1.0), rawprob=_noisy(s.scores, rng, 0.7),
                perplexity=_noisy(s.scores, rng, 0.5), prompt_set=ranked[:int(rng.integers(1, 4))],
                binary={"uncertain": bool(s.scores[top] < 0.6), "label": top}))
        out.append(Record(id=r.id, steps=new_steps, meta={"setting": "sorting"}))
    return out


@pytest.fixture(scope="module")
def records():
    return baseline_records(90, seed=5, steps=2)


def _run(records, out, executor, plots=False, **kw):
    return evaluate(records, METHODS, calibrate_on=50, epsilon=0.2, delta=None, seed=3, out=out,
                    executor=executor, plots=plots, **kw)


@pytest.fixture(scope="module")
def serial(records, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return out, _run(records, out, make_executor("serial"), plots=True)


def test_summary_has_every_method_and_metric(serial):
    out, summary = serial
    assert list(summary) == list(METHODS)
    for m, s in summary.items():
        assert all(k in s for k in KEYS) and s["n"] == 40
        assert s["task_success"]["low"] <= s["task_success"]["value"] <= s["task_success"]["high"]
    assert summary["nohelp"]["help_rate"]["value"] == 0.0
    assert summary["binary"]["set_size"] is None
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(summary))
    report = (out / "report.md").read_text()
    assert "| KnowNo |" in report and "CP w/ Perplexity" in report
    for png in ("success_vs_set_size.png", "success_vs_help.png", "deviation.png"):
        assert (out / png).stat().st_size > 1000


def test_processes_and_ray_give_the_serial_numbers(records, serial, tmp_path):
    import ray

    _, expected = serial
    assert _run(records, tmp_path / "p", make_executor("process", 2), chunk=7) == expected
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert _run(records, tmp_path / "r", make_executor("ray", 2), chunk=20) == expected
    finally:
        ray.shutdown()


def test_resume_judges_only_what_is_missing(records, serial, tmp_path):
    _, expected = serial
    out = tmp_path / "resume"
    _run(records, out, make_executor("serial"))
    journal = out / "outcomes.jsonl"
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:100]) + "\n" + lines[100][:25])  # torn last line
    calls = []
    assert _run(records, out, make_executor("serial"), progress=calls.append) == expected
    assert calls[0] == 100 and sum(calls) == len(METHODS) * 40
    assert len(journal.read_text().splitlines()) == len(lines)
    # another epsilon does not reuse these outcomes
    other = evaluate(records, ["knowno"], calibrate_on=50, epsilon=0.3, delta=None, seed=3,
                     out=out, executor=make_executor("serial"), plots=False)
    assert other["knowno"]["deviation"]["value"] == pytest.approx(
        other["knowno"]["task_success"]["value"] - 0.7)


def test_cli_end_to_end_and_errors(records, tmp_path, capsys):
    path = tmp_path / "rec.jsonl"
    path.write_text("".join(r.to_json_line() + "\n" for r in records))
    base = ["evaluate", "--setting", "sorting", "--records", str(path), "--epsilon", "0.2",
            "--executor", "serial", "--out", str(tmp_path / "o")]
    assert main(base + ["--calibrate-on", "50", "--no-physics", "--methods", "knowno,simple"]) == 0
    assert set(json.loads((tmp_path / "o" / "summary.json").read_text())) == {"knowno", "simple"}
    assert main(base + ["--calibrate-on", "50"]) == 2
    assert "physics episodes need the scenarios" in capsys.readouterr().err
    assert main(base + ["--calibrate-on", "90", "--no-physics"]) == 2
    assert "field 'calibrate-on': must be between 1 and 89" in capsys.readouterr().err
    assert main(base + ["--calibrate-on", "50", "--no-physics", "--methods", "knowno,magic"]) == 2
    assert main([*base[:2], "kitchen", *base[3:], "--calibrate-on", "50", "--no-physics"]) == 2
    assert "records of setting 'sorting'" in capsys.readouterr().err
    with pytest.raises(InputError, match="unknown executor"):
        make_executor("slurm")


def test_separate_test_records_need_only_their_methods_fields(records, tmp_path, capsys):
    cal = [Record(id=f"cal-{r.id}", steps=[Step(scores=s.scores, true=s.true,
                                                 not_listed=s.not_listed) for s in r.steps],
                  meta=r.meta) for r in records[:60]]
    cal_path, test_path = tmp_path / "cal.jsonl", tmp_path / "test.jsonl"
    cal_path.write_text("".join(r.to_json_line() + "\n" for r in cal))
    test_path.write_text("".join(r.to_json_line() + "\n" for r in records[60:]))
    base = ["evaluate", "--setting", "sorting", "--records", str(cal_path), "--test-records",
            str(test_path), "--epsilon", "0.2", "--no-physics", "--out", str(tmp_path / "o")]
    # Ensemble, Prompt Set and Binary need no calibration: scores-only calibration records do.
    assert main(base + ["--methods", "knowno,ensemble,prompt,binary"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert {s["n"] for s in summary.values()} == {30}
    expected = evaluate(cal, ["knowno", "ensemble"], calibrate_on=60, epsilon=0.2, delta=None,
                        seed=0, out=tmp_path / "api", executor=make_executor("serial"),
                        plots=False, test_records=records[60:])
    assert summary["knowno"]["task_success"] == expected["knowno"]["task_success"]
    capsys.readouterr()
    assert main(base + ["--methods", "rawprob"]) == 2  # CP-RawProb calibrates on 'rawprob'
    assert "record 'cal-" in capsys.readouterr().err
    assert main([*base[:5], "--test-records", str(cal_path), *base[7:]]) == 2
    assert "in both the calibration and the test records" in capsys.readouterr().err


def test_physics_for_every_method_from_the_records_own_options(tmp_path, capsys):
    """``knowno evaluate`` with physics on 3 shipped records: every method's executed action
    runs in the real station (replayed from the record, no LLM); each distinct run once,
    reused by a rerun; physical success <= plan success."""
    test = tmp_path / "test.jsonl"
    test.write_text("".join((RECORDS / "bimanual-test.jsonl").read_text().splitlines(keepends=True)[:3]))
    methods = ["knowno", "simple", "nohelp", "binary", "prompt"]
    cache = tmp_path / "executions.jsonl"

    def run(out):
        assert main(["evaluate", "--setting", "bimanual", "--records", str(RECORDS / "bimanual-cal.jsonl"),
                     "--test-records", str(test), "--tasks", str(RECORDS / "bimanual-test-scenarios.jsonl"),
                     "--epsilon", "0.15", "--methods", ",".join(methods), "--executor", "serial",
                     "--cache", str(cache), "--out", str(out)]) == 0, capsys.readouterr().err
        return json.loads((out / "summary.json").read_text())
    summary = run(tmp_path / "a")
    runs = cache.read_text().splitlines()
    assert 1 <= len(runs) <= sum(summary[m]["plan_success"]["value"] * 3 for m in methods) + 1e-9
    for m in methods:
        s = summary[m]
        assert s["task_success_from"] == "physics" and s["n"] == 3
        assert s["task_success"]["value"] <= s["plan_success"]["value"]
    # No Help acts on 1-1 (the Sprite can handed over with the left arm) and on 1-2 (to the
    # right bin with the right arm, the object placed where that arm reaches it): both done
    assert summary["nohelp"]["plan_success"]["value"] == pytest.approx(2 / 3)
    assert summary["nohelp"]["task_success"]["value"] == pytest.approx(2 / 3)
    assert "| No Help |" in (tmp_path / "a" / "report.md").read_text()
    assert run(tmp_path / "b") == summary
    assert cache.read_text().splitlines() == runs
