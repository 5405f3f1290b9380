"""Conformal prediction: exact quantile, conditional level, sets, multi-step and multi-label."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.stats import beta

from calibration.conformal import (ConformalCalibrator, conditional_epsilon, conformal_quantile,
                                   min_calibration_size, prediction_set, quantile_rank)
from calibration.errors import InputError
from calibration.records import Record, Step
from calibration.synthetic import synthetic_records, synthetic_scores


def test_quantile_is_the_kth_smallest_not_the_notebooks_higher_one():
    kappa = np.arange(1, 11) / 10.0  # N = 10
    # eps = 0.2: k = ceil(11 * 0.8) = 9 -> the 9th smallest, 0.9
    assert quantile_rank(10, 0.2) == 9
    assert conformal_quantile(kappa, 0.2) == pytest.approx(0.9)
    notebook = np.quantile(kappa, math.ceil(11 * 0.8) / 10, method="higher")
    assert notebook == pytest.approx(1.0)  # one order statistic more conservative


def test_exact_integer_levels_do_not_round_up():
    # (N+1)(1-eps) = 100 * 0.9 = 90 exactly: k must be 90, not 91.
    assert quantile_rank(99, 0.1) == 90
    assert quantile_rank(19, 0.05) == 19


def test_ties_include_every_label_at_the_threshold():
    kappa = np.full(20, 0.4)
    qhat = conformal_quantile(kappa, 0.1)
    assert qhat == pytest.approx(0.4)
    assert prediction_set({"A": 0.6, "B": 0.6, "C": 0.59}, qhat) == ["A", "B"]


def test_too_few_records_names_the_smallest_n():
    with pytest.raises(InputError, match="need at least 19"):
        conformal_quantile(np.zeros(18), 0.05)
    conformal_quantile(np.zeros(19), 0.05)  # and 19 works


def test_conditional_level_matches_brute_force():
    for n, eps, delta in [(400, 0.15, 0.01), (400, 0.25, 0.01), (50, 0.2, 0.05), (1000, 0.05, 0.1)]:
        eps_hat = conditional_epsilon(n, eps, delta)
        feasible = [v for v in range(1, n + 1) if beta.ppf(delta, n + 1 - v, v) >= 1 - eps]
        assert eps_hat == pytest.approx(max(feasible) / (n + 1))
        assert eps_hat < eps


def test_conditional_level_too_few_names_the_minimum():
    n_min = min_calibration_size(0.15, 0.01)
    assert n_min == math.ceil(math.log(0.01) / math.log(0.85))
    with pytest.raises(InputError, match=f"need at least {n_min}"):
        conditional_epsilon(n_min - 1, 0.15, 0.01)
    conditional_epsilon(n_min, 0.15, 0.01)


def test_artifact_records_both_levels(tmp_path):
    recs = synthetic_records(200, seed=3)
    art = ConformalCalibrator(0.15, 0.01).fit(recs)
    assert art.epsilon == 0.15 and art.delta == 0.01 and art.epsilon_hat < 0.15 and art.n == 200
    assert "0.99" in art.coverage_guarantee and len(art.dataset_sha256) == 64
    art.save(tmp_path / "cal.json")
    assert type(art).load(tmp_path / "cal.json") == art
    marginal = ConformalCalibrator(0.15).fit(recs)
    assert marginal.delta is None and marginal.epsilon_hat == 0.15 and marginal.qhat <= art.qhat


@pytest.mark.parametrize("bad", [0, 1, -0.1, 1.5, float("nan")])
def test_bad_levels_are_rejected(bad):
    with pytest.raises(InputError, match="epsilon"):
        ConformalCalibrator(bad)
    with pytest.raises(InputError, match="delta"):
        ConformalCalibrator(0.1, bad)


def test_multilabel_operator_takes_the_best_true_label():
    rec = Record(id="m", steps=[Step(scores={"A": 0.5, "B": 0.3, "C": 0.2}, true=["B", "C"])])
    assert rec.nonconformity() == pytest.approx(0.7)


def test_multistep_nonconformity_is_the_worst_step():
    rec = Record(id="s", steps=[Step(scores={"A": 0.9, "B": 0.1}, true=["A"]),
                                Step(scores={"A": 0.4, "B": 0.6}, true=["A", "B"])])
    assert rec.nonconformity() == pytest.approx(1 - 0.6)


def test_claim1_sequence_set_equals_product_of_step_sets():
    recs = synthetic_records(300, steps=3, seed=7, multi_label=True)
    qhat = ConformalCalibrator(0.2).fit(recs[:150]).qhat
    for rec in recs[150:]:
        in_sequence_set = rec.nonconformity() <= qhat + 1e-12
        # the best true label of every step lies in that step's causal set
        in_product = all(max(s.true, key=s.scores.get) in prediction_set(s.scores, qhat) for s in rec.steps)
        assert in_sequence_set == in_product


# The two statistical tests below draw fixed examples (derandomize): each passes a bound
# with 3 standard errors of slack, which some seed of a fresh draw per run would cross by chance.
@settings(max_examples=25, deadline=None, derandomize=True)
@given(eps=st.sampled_from([0.05, 0.1, 0.2, 0.3]), seed=st.integers(0, 10_000))
def test_marginal_coverage_holds_on_average(eps, seed):
    probs, true = synthetic_scores(20_000, 5, seed=seed)
    kappa = 1 - probs[np.arange(len(true)), true]
    n_cal, splits, coverage = 200, 100, []
    rng = np.random.default_rng(seed)
    for _ in range(splits):
        idx = rng.permutation(len(kappa))
        qhat = conformal_quantile(kappa[idx[:n_cal]], eps)
        coverage.append(np.mean(kappa[idx[n_cal:n_cal + 1000]] <= qhat + 1e-12))
    # the mean over splits is >= 1-eps up to Monte-Carlo slack (3 standard errors)
    slack = 3 * math.sqrt(eps * (1 - eps) / (splits * 1000)) + 3 * np.std(coverage) / math.sqrt(splits)
    assert np.mean(coverage) >= 1 - eps - slack


@settings(max_examples=10, deadline=None, derandomize=True)
@given(eps=st.sampled_from([0.1, 0.2]), delta=st.sampled_from([0.05, 0.2]), seed=st.integers(0, 10_000))
def test_dataset_conditional_coverage_fails_at_most_delta_of_the_time(eps, delta, seed):
    probs, true = synthetic_scores(40_000, 5, seed=seed)
    kappa = 1 - probs[np.arange(len(true)), true]
    n_cal, splits, below = 300, 200, 0
    rng = np.random.default_rng(seed)
    eps_hat = conditional_epsilon(n_cal, eps, delta)
    # exact test coverage of a threshold: the fraction of the whole pool it covers
    sorted_pool = np.sort(kappa)
    for _ in range(splits):
        qhat = conformal_quantile(kappa[rng.choice(len(kappa), n_cal, replace=False)], eps_hat)
        below += np.searchsorted(sorted_pool, qhat + 1e-12, side="right") / len(kappa) < 1 - eps
    # binomial slack: 3 standard deviations of the failure count
    assert below / splits <= delta + 3 * math.sqrt(delta * (1 - delta) / splits)
