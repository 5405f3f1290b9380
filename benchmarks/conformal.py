"""Calibrate + predict sets for 10^6 single-step records: ours vs. MAPIE's LAC score.

Both run on the same arrays (5 labels, Dirichlet scores, true label drawn from them).
MAPIE wraps the scores in a prefit classifier whose predict_proba returns them.
Prints both thresholds and ``calibration: n=... ours_s=... mapie_s=... speedup=...``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from calibration.conformal import ConformalCalibrator, prediction_sets_array
from calibration.synthetic import synthetic_scores


class ScoresAsClassifier(ClassifierMixin, BaseEstimator):
    """A prefit 'classifier' whose probabilities are the precomputed LLM scores (X itself)."""

    def __init__(self, n_labels: int = 5):
        self.n_labels = n_labels

    def fit(self, X, y=None):
        self.classes_ = np.arange(self.n_labels)
        return self

    def predict_proba(self, X):
        return np.asarray(X)

    def predict(self, X):
        return np.asarray(X).argmax(axis=1)


def ours(cal_p, cal_y, test_p, eps):
    kappa = 1.0 - cal_p[np.arange(len(cal_y)), cal_y]
    artifact = ConformalCalibrator(eps).fit_nonconformity(kappa, sha256="benchmark")
    return artifact.qhat, prediction_sets_array(test_p, artifact.qhat)


def mapie(cal_p, cal_y, test_p, eps):
    from mapie.classification import SplitConformalClassifier

    est = ScoresAsClassifier(cal_p.shape[1]).fit(cal_p, cal_y)
    scc = SplitConformalClassifier(estimator=est, confidence_level=1 - eps, conformity_score="lac", prefit=True)
    scc.conformalize(cal_p, cal_y)
    _, sets = scc.predict_set(test_p)
    qhat = float(np.ravel(scc._mapie_classifier.conformity_score_function_.quantiles_)[0]) \
        if hasattr(scc, "_mapie_classifier") else float("nan")
    return qhat, sets[:, :, 0]


def timed(fn, *args, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--n", type=int, default=1_000_000, help="calibration records (and as many test)")
    p.add_argument("--epsilon", type=float, default=0.1)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    probs, true = synthetic_scores(2 * args.n, 5, seed=0)
    cal_p, cal_y, test_p = probs[: args.n], true[: args.n], probs[args.n:]
    ours_s, (q_ours, s_ours) = timed(ours, cal_p, cal_y, test_p, args.epsilon, repeats=args.repeats)
    mapie_s, (q_mapie, s_mapie) = timed(mapie, cal_p, cal_y, test_p, args.epsilon, repeats=args.repeats)
    agree = float(np.mean(s_ours == s_mapie))
    print(f"thresholds: ours qhat={q_ours:.6f} mapie qhat={q_mapie:.6f}; set membership agreement={agree:.6f}")
    print(f"calibration: n={args.n} ours_s={ours_s:.4f} mapie_s={mapie_s:.4f} speedup={mapie_s / ours_s:.1f} "
          f"set_agreement={agree:.6f}")


if __name__ == "__main__":
    main()
