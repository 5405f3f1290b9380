"""Conditional coverage: Mondrian calibration by a meta key, and metrics by category."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from calibration.conformal import CalibrationArtifact, ConformalCalibrator
from calibration.errors import InputError
from calibration.methods import ConformalRule, judge
from calibration.metrics import summarize, summarize_by, wilson_interval
from calibration.records import load_records

RECORDS = Path(__file__).resolve().parent.parent / "data" / "records"


@pytest.fixture(scope="module")
def kitchen():
    return load_records(RECORDS / "kitchen-cal.jsonl"), load_records(RECORDS / "kitchen-test.jsonl")


@pytest.mark.parametrize("method", ["knowno", "risk"])
def test_each_group_is_calibrated_on_its_own_records(kitchen, method):
    cal, test = kitchen
    art = ConformalCalibrator(0.25, 0.05, method=method, by="category").fit(cal)
    cats = sorted({r.meta["category"] for r in cal})
    assert art.by == "category" and list(art.groups) == cats and art.n == len(cal)
    for c in cats:
        own = ConformalCalibrator(0.25, 0.05, method=method).fit([r for r in cal if r.meta["category"] == c])
        fit = art.groups[c]
        assert (fit.qhat, fit.epsilon_hat, fit.n, fit.act_threshold) == \
            (own.qhat, own.epsilon_hat, own.n, own.act_threshold)
        # a record of group c is decided with c's thresholds
        mine, theirs = ConformalRule(art), ConformalRule(own)
        for r in (r for r in test if r.meta["category"] == c):
            assert judge(r, mine) == judge(r, theirs)
    assert art.qhat == max(f.qhat for f in art.groups.values())
    assert f"Mondrian, by meta.category ({len(cats)} groups" in art.coverage_guarantee
    assert CalibrationArtifact.model_validate_json(art.model_dump_json()) == art


def test_groups_a_decision_cannot_place_are_errors(kitchen):
    cal, test = kitchen
    art = ConformalCalibrator(0.25, by="category").fit(cal)
    with pytest.raises(InputError, match="no calibration for category='unknown'; it has "):
        art.thresholds("unknown")
    assert art.thresholds() == (art.qhat, None)  # no group: what holds for every group
    bare = test[0].model_copy(update={"meta": {}})
    with pytest.raises(InputError, match=f"record {bare.id!r} is grouped by meta.category, which has none"):
        judge(bare, ConformalRule(art))
    with pytest.raises(ValueError, match="'by' and 'groups' go together"):
        CalibrationArtifact.model_validate({**art.model_dump(), "groups": None})


def test_too_small_a_group_names_the_smallest_and_the_n_needed(kitchen):
    cal, _ = kitchen
    sizes = {}
    for r in cal:
        sizes[r.meta["category"]] = sizes.get(r.meta["category"], 0) + 1
    smallest = min(sizes, key=sizes.get)
    with pytest.raises(InputError, match=rf"group category='{smallest}' has {sizes[smallest]} "
                       r"calibration records, too few for epsilon=0.05 with delta=0.01: need at "
                       rf"least 90 \(7 of 7 groups have fewer\)"):
        ConformalCalibrator(0.05, 0.01, by="category").fit(cal)


def test_calibrate_by_on_the_command_line(tmp_path):
    cal = RECORDS / "kitchen-cal.jsonl"
    out = tmp_path / "by.json"
    run = lambda *a: subprocess.run([sys.executable, "-m", "knowno_drake.cli", "calibrate", str(cal), *a],
                                    capture_output=True, text=True)
    done = run("--epsilon", "0.15", "--delta", "0.01", "--by", "category", "--out", str(out))
    assert done.returncode == 0, done.stderr
    art = json.loads(out.read_text())
    assert art["by"] == "category" and len(art["groups"]) == 7 and "category=winograd: N=" in done.stdout
    bad = run("--epsilon", "0.02", "--delta", "0.01", "--by", "category", "--out", str(tmp_path / "x.json"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert bad.stderr.startswith(f"knowno calibrate: error: {cal}, field 'meta.category': group category=")
    assert "need at least 228" in bad.stderr and not (tmp_path / "x.json").exists()
    example = Path(__file__).resolve().parents[1] / "data" / "examples" / "records.jsonl"
    bare = subprocess.run([sys.executable, "-m", "knowno_drake.cli", "calibrate", str(example),
                           "--epsilon", "0.2", "--by", "category", "--out", str(tmp_path / "y.json")],
                          capture_output=True, text=True)
    assert bare.returncode == 2 and bare.stderr == (
        f"knowno calibrate: error: {example}:1, field 'meta.category': record 'synthetic-0-0' is "
        "grouped by meta.category, which has none\n")


def test_summaries_by_group_are_the_groups_summaries(kitchen):
    cal, test = kitchen
    rule = ConformalRule(ConformalCalibrator(0.15, 0.01).fit(cal))
    outcomes = [judge(r, rule) for r in test]
    cats = [r.meta["category"] for r in test]
    by = summarize_by(outcomes, cats, 0.15)
    assert list(by) == sorted(set(cats))
    for c, s in by.items():
        hits = sum(o.success for o, k in zip(outcomes, cats) if k == c)
        n = cats.count(c)
        assert s["n"] == n and s["task_success"]["value"] == hits / n
        assert (s["task_success"]["low"], s["task_success"]["high"]) == wilson_interval(hits, n)
        assert s == summarize([o for o, k in zip(outcomes, cats) if k == c], 0.15)


def test_evaluate_reports_by_category_and_calibrates_by_group(kitchen, tmp_path):
    from knowno_drake.evaluate import evaluate
    from knowno_drake.executors import make_executor

    cal, test = kitchen
    kw = dict(calibrate_on=200, epsilon=0.25, delta=None, seed=0, executor=make_executor("serial"),
              test_records=test[:120], plots=False)
    summary = evaluate(cal[:200], ["knowno", "risk"], out=tmp_path / "by", by="category", **kw)
    for m in ("knowno", "risk"):
        by = summary[m]["by_category"]
        assert sum(c["n"] for c in by.values()) == 120 and set(by) == {r.meta["category"] for r in test[:120]}
    art = ConformalCalibrator(0.25, by="category").fit(cal[:200])
    expected = [judge(r, ConformalRule(art)).success for r in test[:120]]
    assert summary["knowno"]["task_success"]["value"] == sum(expected) / 120
    report = (tmp_path / "by" / "report.md").read_text()
    assert "By category" in report and "| Risk-controlled | winograd |" in report
    pooled = evaluate(cal[:200], ["knowno"], out=tmp_path / "pooled", **kw)
    assert pooled["knowno"] != summary["knowno"]  # the groups' thresholds were used

