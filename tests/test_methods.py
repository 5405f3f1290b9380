"""Baseline set rules and metrics on hand-made records."""
import pytest

from calibration.methods import (BinaryRule, CumulativeRule, NoHelpRule, PromptSetRule, judge, make_rule)
from calibration.metrics import summarize, wilson_interval
from calibration.records import BinaryAnswer, Record, Step

STEP = dict(scores={"A": 0.5, "B": 0.3, "C": 0.15, "D": 0.04, "E": 0.01}, not_listed="E")


def rec(true, **extra):
    return Record(id="r", steps=[Step(true=true, **STEP, **extra)])


def test_simple_set_is_cumulative_thresholding():
    rule = CumulativeRule("simple", 0.2, "scores")
    assert rule.decide(rec(["A"]).steps[0]).set == ("A", "B")  # 0.5 + 0.3 >= 0.8
    assert CumulativeRule("simple", 0.5, "scores").decide(rec(["A"]).steps[0]).set == ("A",)


def test_ensemble_uses_frequencies():
    r = rec(["C"], ensemble={"A": 0.1, "B": 0.0, "C": 0.9, "D": 0.0, "E": 0.0})
    d = make_rule("ensemble", epsilon=0.15).decide(r.steps[0])
    assert d.set == ("C",) and not d.help and judge(r, make_rule("ensemble", epsilon=0.15)).plan_success


def test_nohelp_never_asks_and_fails_on_not_listed():
    assert judge(rec(["A"]), NoHelpRule()).plan_success
    o = judge(rec(["B"]), NoHelpRule())
    assert not o.plan_success and not o.help
    r = Record(id="e", steps=[Step(scores={"A": 0.2, "E": 0.8}, true=["E"], not_listed="E")])
    assert not judge(r, NoHelpRule()).plan_success  # cannot act on "not listed"


def test_prompt_set_and_binary_read_the_llms_answer():
    o = judge(rec(["B"], prompt_set=["A", "B"]), PromptSetRule())
    assert o.help and o.plan_success and o.covered
    certain_wrong = judge(rec(["B"], binary=BinaryAnswer(uncertain=False, label="A")), BinaryRule())
    assert not certain_wrong.plan_success and not certain_wrong.help and certain_wrong.covered is None
    assert judge(rec(["B"], binary=BinaryAnswer(uncertain=True)), BinaryRule()).plan_success


def test_lone_not_listed_asks_and_succeeds_when_acceptable():
    r = Record(id="e", steps=[Step(scores={"A": 0.05, "E": 0.95}, true=["E"], not_listed="E")])
    o = judge(r, make_rule("knowno", epsilon=0.5, calibration=[r] * 3))
    assert o.steps[0].set == ("E",) and o.help and o.plan_success


def test_missing_baseline_field_is_a_clear_error():
    from calibration.errors import InputError
    with pytest.raises(InputError, match="needs the step field 'ensemble'"):
        judge(rec(["A"]), make_rule("ensemble", epsilon=0.1))


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_summary_counts_steps_and_trials():
    multi = Record(id="m", steps=[Step(true=["A"], **STEP), Step(true=["B"], **STEP)])
    rule = CumulativeRule("simple", 0.6, "scores")  # always {A}
    s = summarize([judge(multi, rule), judge(rec(["A"]), rule)], epsilon=0.6)
    assert s["task_success"]["value"] == 0.5 and s["help_rate"]["value"] == 0.0
    assert s["set_size"] == 1.0 and s["deviation"]["value"] == pytest.approx(0.5 - 0.4)


def test_help_per_step_stops_at_the_first_failed_step():
    """Deployment never reaches the steps after a failure: they are not counted."""
    first_fails = Record(id="f", steps=[Step(true=["B"], **STEP), Step(true=["A"], **STEP),
                                        Step(true=["A"], **STEP)])
    o = judge(first_fails, NoHelpRule())
    assert not o.plan_success and len(o.steps) == 1
    asks_then = judge(first_fails, CumulativeRule("simple", 0.2, "scores"))  # {A, B}: asks each step
    assert asks_then.plan_success and len(asks_then.steps) == 3
    s = summarize([o, judge(rec(["A"]), NoHelpRule())])
    assert s["help_rate"]["n"] == 2 and s["set_size"] is None  # No Help shows no set


def test_execution_truth_calibrates_on_options_that_execute():
    from calibration.conformal import ConformalCalibrator
    from calibration.errors import InputError

    def r(i, executes):
        return Record(id=f"r{i}", steps=[Step(true=["A", "B"], executes=executes, **STEP)],
                      meta={"execution": {"judged_by": "x"}})
    plan = ConformalCalibrator(0.2, method="knowno").fit([r(i, ["B"]) for i in range(9)])
    execution = ConformalCalibrator(0.2, truth="execution").fit([r(i, ["B"]) for i in range(9)])
    assert plan.qhat == pytest.approx(0.5) and execution.qhat == pytest.approx(0.7)
    assert execution.truth == "execution" and "executes physically" in execution.coverage_guarantee
    with pytest.raises(InputError, match="3 of 9 calibration scenarios have no true option"):
        ConformalCalibrator(0.2, truth="execution").fit([r(i, [] if i < 3 else ["A"]) for i in range(9)])
    with pytest.raises(InputError, match="needs 'executes'"):
        ConformalCalibrator(0.2, truth="execution").fit([rec(["A"])] * 9)
    mixed = [r(i, ["A"]) for i in range(8)] + [Record(id="o", steps=r(0, ["A"]).steps,
                                                     meta={"execution": {"judged_by": "y"}})]
    with pytest.raises(InputError, match="may not mix execution provenances"):
        ConformalCalibrator(0.2, truth="execution").fit(mixed)
