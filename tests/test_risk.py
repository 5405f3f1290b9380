"""Risk-controlled acting: tau and qhat against a reference written here, the decision rule,
and the guarantee on random splits (fixed examples: the statistical tests cannot flake)."""
from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.stats import beta

from calibration.conformal import CalibrationArtifact, ConformalCalibrator, risk_threshold
from calibration.errors import InputError
from calibration.methods import ConformalRule, Scores, decide, judge, make_rule
from calibration.records import Record, Step, load_records
from calibration.synthetic import synthetic_records

RECORDS = Path(__file__).resolve().parent.parent / "data" / "records"
GRID = [(1000 - i) / 1000 for i in range(1001)]  # 1, 0.999, ..., 0


# --- the reference: the rule and both bounds written out from their definitions ---------

def ref_top(step: Step) -> str:
    return sorted(step.scores, key=lambda y: (-step.scores[y], list(step.scores).index(y)))[0]


def ref_actionable(step: Step, label: str) -> bool:
    return step.actions[label] is not None if step.actions is not None else label != step.not_listed


def ref_acts_wrong(record: Record, tau: float) -> bool:
    """Acting alone on the top option whenever it scores >= tau acts on an unacceptable
    option at some step of the record's branch."""
    return any(s.scores[ref_top(s)] >= tau and ref_actionable(s, ref_top(s))
               and ref_top(s) not in s.true for s in record.steps)


def ref_binom_cdf(k: int, n: int, p: Fraction) -> Fraction:
    return sum(math.comb(n, j) * p ** j * (1 - p) ** (n - j) for j in range(k + 1))


def ref_tau(records, alpha: float, delta: float | None):
    """Fixed-sequence Learn-then-Test (exact binomial p-values) or conformal risk control."""
    n, a, best = len(records), Fraction(alpha), None
    for tau in GRID:
        k = sum(ref_acts_wrong(r, tau) for r in records)
        ok = (ref_binom_cdf(k, n, a) <= Fraction(delta)) if delta is not None else Fraction(k + 1, n + 1) <= a
        if not ok:
            break
        best = tau
    return best


def ref_qhat(records, epsilon: float, delta: float | None) -> float:
    n = len(records)
    kappa = sorted(1 - min(max(s.scores[y] for y in s.true) for s in r.steps) for r in records)
    if delta is not None:
        epsilon = max(v for v in range(1, n + 1) if beta.ppf(delta, n + 1 - v, v) >= 1 - epsilon) / (n + 1)
    return kappa[math.ceil((n + 1) * (1 - epsilon) - 1e-9) - 1]


def ref_decide(step: Step, qhat: float, tau: float | None):
    top = ref_top(step)
    if tau is not None and step.scores[top] >= tau and ref_actionable(step, top):
        return (top,), False, top
    chosen = tuple(y for y in sorted(step.scores, key=lambda y: -step.scores[y])
                   if step.scores[y] >= 1 - qhat - 1e-12)
    acts = len(chosen) == 1 and ref_actionable(step, chosen[0])
    return chosen, not acts, chosen[0] if acts else None


CASES = [("kitchen", 0.15, 0.01), ("kitchen", 0.25, None), ("sorting", 0.15, 0.01),
         ("tabletop", 0.15, 0.01), ("bimanual", 0.25, 0.01)]


@pytest.mark.parametrize("setting,epsilon,delta", CASES)
def test_tau_qhat_and_decisions_match_the_reference(setting, epsilon, delta):
    cal = load_records(RECORDS / f"{setting}-cal.jsonl")[:150]
    test = load_records(RECORDS / f"{setting}-test.jsonl")[:100]
    art = ConformalCalibrator(epsilon, delta, method="risk").fit(cal)
    half_delta = None if delta is None else delta / 2
    assert art.act_risk == epsilon / 2
    assert art.act_threshold == ref_tau(cal, epsilon / 2, half_delta)
    assert art.qhat == ref_qhat(cal, epsilon / 2, half_delta)
    rule = ConformalRule(art)
    for r in test:
        for s in r.steps:
            d = rule.decide(s)
            assert (d.set, d.help, d.chosen) == ref_decide(s, art.qhat, art.act_threshold), r.id


def test_synthetic_multistep_matches_the_reference():
    recs = synthetic_records(120, steps=3, seed=11, multi_label=True)
    for delta in (0.2, None):
        art = ConformalCalibrator(0.3, delta, method="risk").fit(recs)
        assert art.act_threshold == ref_tau(recs, 0.15, None if delta is None else delta / 2)
        assert art.act_threshold is not None  # the test exercises a threshold


def test_risk_threshold_edges():
    assert risk_threshold(np.full(400, -np.inf), 0.075, 0.005) == 0.0  # no top is ever wrong
    assert risk_threshold(np.full(20, -np.inf), 0.075, 0.005) is None  # 0.925^20 > 0.005
    assert risk_threshold(np.full(20, -np.inf), 0.075, None) == 0.0  # 1/21 <= 0.075
    assert risk_threshold(np.full(400, 1.0), 0.075, 0.005) is None  # wrong even at score 1
    # 150 of 400 lose at every tau <= 0.5: the sequence stops just above it
    w = np.concatenate([np.full(150, 0.5), np.full(250, -np.inf)])
    assert risk_threshold(w, 0.3, 0.05) == risk_threshold(w, 0.3, None) == 0.501


def _step(scores, true, actions=None):
    return Step(scores=scores, true=true, not_listed="E", actions=actions)


def test_decide_acts_alone_only_on_an_action_at_tau():
    art = ConformalCalibrator(0.3, method="risk").fit([Record(id=f"r{i}", steps=[_step(
        {"A": 0.5, "B": 0.3, "E": 0.2}, ["A"])]) for i in range(30)])
    assert art.act_threshold == 0.0  # the top is always right here
    step = _step({"A": 0.4, "B": 0.35, "E": 0.25}, ["B"], {"A": {"objects": ["x"], "target": "y"},
                                                           "B": {"objects": ["z"], "target": "y"}, "E": None})
    d = decide(Scores("scores", step.scores), art, {"A": 1, "B": 1, "E": None})
    assert d.set == ("A",) and not d.help and d.chosen == "A" and ">= tau 0" in d.why
    assert not judge(Record(id="t", steps=[step]), ConformalRule(art)).plan_success
    sure = {"A": 0.6, "B": 0.3, "E": 0.1}
    unparsed = decide(Scores("scores", sure), art, {"A": None, "B": 1, "E": None})
    assert unparsed.help and unparsed.set == ("A",) and "not an action" in unparsed.why  # KnowNo's set
    not_listed = decide(Scores("scores", {"E": 0.6, "A": 0.4}), art, {"A": 1, "E": None})
    assert not_listed.help  # "not listed" on top is never acted on


def test_artifact_states_and_checks_the_risk_fields(tmp_path):
    recs = synthetic_records(300, seed=4, multi_label=True)
    art = ConformalCalibrator(0.2, 0.05, method="risk").fit(recs)
    assert art.method == "risk" and art.act_risk == 0.1 and art.epsilon == 0.2
    g = art.coverage_guarantee
    assert "at most 0.1" in g and "at least 0.9" in g and "task success is at least 0.8" in g
    assert "Learn-then-Test" in g and f"tau={art.act_threshold:.4g}" in g and "0.95" in g
    assert "conformal risk control" in ConformalCalibrator(0.2, method="risk").fit(recs).coverage_guarantee
    art.save(tmp_path / "risk.json")
    assert CalibrationArtifact.load(tmp_path / "risk.json") == art
    fields = art.model_dump()
    with pytest.raises(ValueError, match="needs act_risk"):
        CalibrationArtifact.model_validate({**fields, "act_risk": None})
    with pytest.raises(ValueError, match="belong to risk-controlled acting"):
        CalibrationArtifact.model_validate({**fields, "method": "knowno"})
    with pytest.raises(InputError, match="too few for method 'risk' at epsilon=0.2 with delta=0.05 "
                       r"\(its set at epsilon=0.1 with delta=0.025\): need at least 36"):
        ConformalCalibrator(0.2, 0.05, method="risk").fit(recs[:35])  # 0.9^35 > 0.025


def test_make_rule_fits_risk_like_the_calibrator():
    recs = synthetic_records(100, seed=2)
    assert make_rule("risk", epsilon=0.2, calibration=recs).artifact == \
        ConformalCalibrator(0.2, method="risk").fit(recs)


# --- the guarantee on random splits --------------------------------------------------------

def _pool(n: int, steps: int, seed: int):
    """Per record of a large pool: nonconformity, wrong-top score, and (single step) whether
    the top option is an action that is wrong, for the exact failure rate."""
    recs = synthetic_records(n, steps=steps, seed=seed, multi_label=True)
    kappa = np.array([r.nonconformity() for r in recs])
    wrong = np.array([r.wrong_top_score() for r in recs])
    return recs, kappa, wrong


@settings(max_examples=8, deadline=None, derandomize=True)
@given(eps=st.sampled_from([0.1, 0.2, 0.3]), steps=st.sampled_from([1, 3]), seed=st.integers(0, 10_000))
def test_the_bound_holds_on_at_least_1_minus_delta_of_splits(eps, steps, seed):
    delta, n_cal, splits = 0.2, 300, 200
    recs, kappa, wrong = _pool(6000, steps, seed)
    cal, marginal = (ConformalCalibrator(eps, d, method="risk") for d in (delta, None))
    rng = np.random.default_rng(seed)
    risk_over = fail_over = 0
    marginal_risk = []
    for _ in range(splits):
        idx = rng.choice(len(recs), n_cal, replace=False)
        art = cal.fit_nonconformity(kappa[idx], "split", None, wrong[idx])
        tau = math.inf if art.act_threshold is None else art.act_threshold
        risk_over += np.mean(wrong >= tau) > cal.act_risk  # the pool is the distribution
        # every failure is acting alone wrongly or a set missing every true option
        fail_over += np.mean((wrong >= tau) | (kappa > art.qhat + 1e-12)) > eps
        crc = marginal.fit_nonconformity(kappa[idx], "split", None, wrong[idx]).act_threshold
        marginal_risk.append(np.mean(wrong >= (math.inf if crc is None else crc)))
    slack = 3 * math.sqrt(delta * (1 - delta) / splits)
    assert risk_over / splits <= delta / 2 + slack
    assert fail_over / splits <= delta + slack
    # conformal risk control: the risk holds on average over calibration sets
    assert np.mean(marginal_risk) <= cal.act_risk + 3 * np.std(marginal_risk) / math.sqrt(splits)


def test_every_failure_is_acting_alone_wrongly_or_a_missed_set():
    """What the union bound above counts: a judged failure is one of its two events."""
    recs, kappa, wrong = _pool(600, 3, 5)
    art = ConformalCalibrator(0.3, 0.2, method="risk").fit(recs[:300])
    rule = ConformalRule(art)
    assert art.act_threshold is not None
    failed = 0
    for r, k, w in zip(recs[300:], kappa[300:], wrong[300:]):
        if not judge(r, rule).plan_success:
            failed += 1
            assert w >= art.act_threshold or k > art.qhat + 1e-12, r.id
    assert failed > 10
