"""Split conformal prediction for MCQA planners (paper sections 3.1-3.3, appendix A2-A4).

``qhat`` is the exact k-th smallest nonconformity score, ``k = ceil((N+1)(1-eps))``;
with ``delta`` the level is first lowered to the dataset-conditional ``eps_hat`` of
eq. (2). The prediction set is ``{y : f(y) >= 1 - qhat}``; multi-step sets use the
same ``qhat`` at every step (claim 1).
"""
from __future__ import annotations

import math
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Annotated, Iterable, Mapping, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from calibration.atomic import atomic_write, read_text
from calibration.errors import InputError, describe_validation
from calibration.provenance import Provenance, common_provenance
from calibration.records import TRUTHS, Record, dataset_sha256
from calibration.registry import METHODS, calibrated_methods

# Scores equal to the threshold belong to the set; this absorbs 1 - (1 - s) != s rounding.
INCLUSION_TOLERANCE = 1e-12


def _check_level(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and 0.0 < value < 1.0):
        raise InputError(f"{name} must be a number strictly between 0 and 1, got {value!r}")
    return float(value)


def _beta_ppf(q: float, a: float, b: float) -> float:
    from scipy.stats import beta  # imported on first use: it costs ~1 s at CLI start-up

    return float(beta.ppf(q, a, b))


def min_calibration_size(epsilon: float, delta: float | None = None) -> int:
    """The smallest N for which calibration at ``epsilon`` (and ``delta``) is possible."""
    if delta is None:  # need ceil((N+1)(1-eps)) <= N, i.e. N >= 1/eps - 1
        n = max(1, math.floor(1.0 / epsilon - 1.0) - 1)
        while math.ceil((n + 1) * (1.0 - epsilon) - 1e-9) > n:
            n += 1
        return n
    n = max(1, math.floor(math.log(delta) / math.log(1.0 - epsilon)) - 1)  # v = 1: delta^(1/N) >= 1-eps
    while _beta_ppf(delta, n, 1) < 1.0 - epsilon:
        n += 1
    return n


def _too_few(n: int, epsilon: float, delta: float | None) -> InputError:
    return InputError(f"{n} calibration records are too few for epsilon={epsilon:g}"
                      f"{_with_delta(delta)}: need at least {min_calibration_size(epsilon, delta)}")


def quantile_rank(n: int, epsilon: float) -> int:
    """``k = ceil((N+1)(1-eps))``; an error naming the smallest workable N when k > N."""
    k = math.ceil((n + 1) * (1.0 - epsilon) - 1e-9)
    if k > n:
        raise _too_few(n, epsilon, None)
    return max(k, 1)


def conformal_quantile(nonconformity: np.ndarray, epsilon: float) -> float:
    """The exact k-th smallest nonconformity score (no interpolation)."""
    kappa = np.asarray(nonconformity, dtype=float)
    k = quantile_rank(kappa.size, epsilon)
    return float(np.partition(kappa, k - 1)[k - 1])


def conditional_epsilon(n: int, epsilon: float, delta: float) -> float:
    """Largest ``eps_hat = v/(N+1)`` with ``Beta^-1_{N+1-v, v}(delta) >= 1 - eps`` (eq. 2)."""
    def ok(v: int) -> bool:
        return _beta_ppf(delta, n + 1 - v, v) >= 1.0 - epsilon

    if n < 1 or not ok(1):
        raise _too_few(n, epsilon, delta)
    lo, hi = 1, n  # ok(lo) holds; the ppf decreases as v grows
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid - 1)
    return lo / (n + 1)


def prediction_set(scores: Mapping[str, float], qhat: float) -> list[str]:
    """Labels with ``score >= 1 - qhat``, highest score first (ties keep label order)."""
    threshold = 1.0 - qhat - INCLUSION_TOLERANCE
    chosen = [y for y, s in scores.items() if s >= threshold]
    return sorted(chosen, key=lambda y: -scores[y])


def prediction_sets_array(probs: np.ndarray, qhat: float) -> np.ndarray:
    """Vectorised sets: a boolean (records x labels) membership matrix."""
    return np.asarray(probs) >= 1.0 - qhat - INCLUSION_TOLERANCE


def check_execution(records: Sequence[Record]) -> None:
    """The records' ``executes`` fields were all made by the same code (meta.execution)."""
    first = records[0].execution if records else None
    for r in records:
        if r.execution != first:
            raise InputError(f"record {r.id!r} was executed by {r.execution!r}, but "
                             f"{records[0].id!r} by {first!r}: one calibration set may not mix "
                             "execution provenances", field="meta.execution")


def _package_version() -> str:
    try:
        return f"knowno-drake {version('knowno-drake')}"
    except PackageNotFoundError:
        return "knowno-drake (source tree)"


Level = Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)]
Unit = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]

# Risk-controlled acting: alpha = ACT_SHARE * epsilon is the risk of acting alone on an
# unacceptable option, the rest of epsilon the set's; delta is split alike (docs/design.md).
ACT_SHARE = 0.5
# The thresholds tau tested, in the fixed order Learn-then-Test tests them: 1, 0.999, ..., 0.
TAU_GRID = tuple(round(1 - i / 1000, 3) for i in range(1001))


def risk_threshold(wrong_top: np.ndarray, alpha: float, delta: float | None) -> float | None:
    """The lowest tau of TAU_GRID at which acting alone on a top option scoring >= tau is
    certified to act on an unacceptable one with risk <= alpha; None when even tau = 1 is not.

    ``wrong_top[i]`` is record i's loss point (Record.wrong_top_score): it loses at every
    tau <= it. With ``delta``: Learn-then-Test, the null "risk(tau) > alpha" rejected at
    exact binomial p-value ``P(Binom(N, alpha) <= losses(tau)) <= delta``, tested from
    tau = 1 down in fixed sequence until the first acceptance (the FWER is delta, so the
    bound holds with probability 1-delta over the records). Without: conformal risk
    control, the lowest tau of the descending run with ``(losses(tau) + 1)/(N + 1) <= alpha``
    (the risk holds in expectation over the records)."""
    from scipy.stats import binom  # imported on first use, as _beta_ppf

    w = np.sort(np.asarray(wrong_top, dtype=float))
    n = w.size
    taus = np.asarray(TAU_GRID)
    losses = n - np.searchsorted(w, taus, side="left")  # records with wrong_top >= tau
    ok = (binom.cdf(losses, n, alpha) <= delta) if delta is not None else ((losses + 1) / (n + 1) <= alpha)
    run = int(np.argmin(ok)) if not ok.all() else len(ok)  # the fixed sequence stops at the first failure
    return None if run == 0 else float(taus[run - 1])


class GroupFit(BaseModel):
    """The thresholds fitted on one group's records (Mondrian CP) or on all of them."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)
    qhat: Unit
    epsilon_hat: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    n: Annotated[int, Field(ge=1)]
    act_threshold: Unit | None = None


class CalibrationArtifact(BaseModel):
    """The result of calibration (docs/design.md "Calibration artifact"), with the provenance of
    the records it was fitted on (None for records without one)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)
    qhat: Unit
    epsilon: Level
    delta: Level | None
    epsilon_hat: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    n: Annotated[int, Field(ge=1)]
    method: str = "knowno"
    score_field: str = "scores"  # the step field it was fitted on; decide() applies it to no other
    truth: str = "plan"  # "execution": fitted on acceptable options that also executed
    coverage_guarantee: str
    dataset_sha256: str
    created_by: str
    provenance: Provenance | None = None
    # Risk-controlled acting (method "risk"): the risk alpha of acting alone, and tau (None:
    # never acts on the top score alone; the set decides, as KnowNo).
    act_risk: Level | None = None
    act_threshold: Unit | None = None
    # Mondrian CP: the meta key calibrated by and each value's thresholds; the top-level
    # ones are then those that meet every group's guarantee (the largest qhat and tau).
    by: str | None = None
    groups: dict[str, GroupFit] | None = None

    @field_validator("epsilon_hat")
    @classmethod
    def _epsilon_hat(cls, v, info):
        epsilon = info.data.get("epsilon")
        if epsilon is not None and v > epsilon:
            raise ValueError(f"epsilon_hat {v!r} exceeds epsilon {epsilon!r}")
        return v

    @field_validator("method")
    @classmethod
    def _method(cls, v):
        if v not in calibrated_methods():
            raise ValueError(f"unknown conformal method {v!r}; choose from {sorted(calibrated_methods())}")
        return v

    @model_validator(mode="before")
    @classmethod
    def _field_of_method(cls, data):
        """Artifacts written before ``score_field`` existed were fitted on their method's."""
        if isinstance(data, dict) and "score_field" not in data and data.get("method") in calibrated_methods():
            data = {**data, "score_field": METHODS[data["method"]].field}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        field = METHODS[self.method].field
        if self.score_field != field:
            raise ValueError(f"score_field {self.score_field!r} is not the field of method "
                             f"{self.method!r} ({field!r})")
        if self.truth not in TRUTHS:
            raise ValueError(f"truth must be one of {', '.join(TRUTHS)}, got {self.truth!r}")
        risk = METHODS[self.method].rule == "risk"
        if risk and self.act_risk is None:
            raise ValueError(f"method {self.method!r} needs act_risk (the risk of acting alone)")
        if not risk and (self.act_risk, self.act_threshold) != (None, None):
            raise ValueError(f"act_risk and act_threshold belong to risk-controlled acting, not "
                             f"to method {self.method!r}")
        if (self.by is None) != (self.groups is None):
            raise ValueError("'by' and 'groups' go together (Mondrian calibration)")
        return self

    def thresholds(self, group: str | None = None) -> tuple[float, float | None]:
        """``(qhat, tau)``: the set's threshold and the top score to act alone at (or None),
        of ``group`` (the value of ``meta[by]``) when calibrated by groups; without a group,
        the thresholds that meet every group's guarantee."""
        if self.groups is None or group is None:
            return self.qhat, self.act_threshold
        fit = self.groups.get(group)
        if fit is None:
            raise InputError(f"the artifact has no calibration for {self.by}={group!r}; it has "
                             f"{', '.join(self.groups)}", field=f"meta.{self.by}")
        return fit.qhat, fit.act_threshold

    def prediction_set(self, scores: Mapping[str, float]) -> list[str]:
        return prediction_set(scores, self.qhat)

    def save(self, path: str | Path) -> None:
        with atomic_write(path) as f:
            f.write(self.model_dump_json(indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "CalibrationArtifact":
        text = read_text(path, "calibration artifact")
        try:
            return cls.model_validate_json(text)
        except ValidationError as e:
            field, msg = describe_validation(e)
            raise InputError(msg, path=str(path), field=field or None) from None


class ConformalCalibrator:
    """MAPIE-style calibrator: ``ConformalCalibrator(eps, delta).fit(records)`` -> artifact.

    For risk-controlled acting (method ``risk``) epsilon and delta are split: alpha =
    ACT_SHARE * epsilon with delta/2 for acting alone (:func:`risk_threshold`), the rest of
    epsilon with delta/2 for the set. With ``by`` (a ``meta`` key), Mondrian CP: each value
    of ``meta[by]`` is calibrated on its own records."""

    def __init__(self, epsilon: float, delta: float | None = None, method: str = "knowno",
                 truth: str = "plan", by: str | None = None):
        self.epsilon = _check_level("epsilon", epsilon)
        self.delta = None if delta is None else _check_level("delta", delta)
        if method not in calibrated_methods():
            raise InputError(f"unknown conformal method {method!r}; choose from {sorted(calibrated_methods())}")
        if truth not in TRUTHS:
            raise InputError(f"unknown truth {truth!r}; choose from {', '.join(TRUTHS)}", field="truth")
        if by is not None and not by:
            raise InputError("the meta key to calibrate by is empty", field="by")
        self.method, self.truth, self.field, self.by = method, truth, METHODS[method].field, by
        risk = METHODS[method].rule == "risk"
        self.act_risk = ACT_SHARE * self.epsilon if risk else None
        # the set's level and confidence (delta is split evenly with acting alone)
        self.set_epsilon = self.epsilon - (self.act_risk or 0.0)
        self.set_delta = self.delta / 2 if risk and self.delta is not None else self.delta

    def min_records(self) -> int:
        """The smallest number of calibration records this calibration needs (per group)."""
        return min_calibration_size(self.set_epsilon, self.set_delta)

    def _level(self) -> str:
        level = f"epsilon={self.epsilon:g}{_with_delta(self.delta)}"
        if self.act_risk is None:
            return level
        return f"{level} (its set at epsilon={self.set_epsilon:g}{_with_delta(self.set_delta)})"

    def fit(self, records: Sequence[Record]) -> CalibrationArtifact:
        need = [self.field] + (["executes"] if self.truth == "execution" else [])
        for name in need:
            missing = [r.id for r in records if not r.holds(name)]
            if missing:
                raise InputError(f"method {self.method!r} (truth {self.truth!r}) needs '{name}' in "
                                 f"every step; record {missing[0]!r} has none ({len(missing)} "
                                 "records lack it)")
        provenance = common_provenance(records, field=self.field)
        if self.truth == "execution":
            check_execution(records)
        kappa = np.fromiter((r.nonconformity(self.field, self.truth) for r in records), float,
                            len(records))
        wrong_top = None
        if self.act_risk is not None:
            wrong_top = np.fromiter((r.wrong_top_score(self.field, self.truth) for r in records),
                                    float, len(records))
        if self.by is None:
            return self.fit_nonconformity(kappa, dataset_sha256(records), provenance, wrong_top)
        keys = np.array([r.group(self.by) for r in records], dtype=object)
        groups = {g: np.flatnonzero(keys == g) for g in sorted(set(keys))}
        small = [g for g, ix in groups.items() if ix.size < self.min_records()]
        if small:
            g = min(small, key=lambda g: groups[g].size)
            raise InputError(f"group {self.by}={g!r} has {groups[g].size} calibration records, too "
                             f"few for {self._level()}: need at least {self.min_records()} "
                             f"({len(small)} of {len(groups)} groups have fewer)", field=f"meta.{self.by}")
        fits = {g: self._fit(kappa[ix], None if wrong_top is None else wrong_top[ix])
                for g, ix in groups.items()}
        taus = [f.act_threshold for f in fits.values()]
        # Without a group, the thresholds that meet every group's guarantee.
        joint = GroupFit(qhat=max(f.qhat for f in fits.values()),
                         epsilon_hat=min(f.epsilon_hat for f in fits.values()), n=len(records),
                         act_threshold=None if None in taus or self.act_risk is None else max(taus))
        return self._artifact(joint, dataset_sha256(records), provenance, fits)

    def fit_nonconformity(self, nonconformity: Iterable[float], sha256: str,
                          provenance: dict | None = None,
                          wrong_top: np.ndarray | None = None) -> CalibrationArtifact:
        """The artifact from each record's nonconformity (and, for risk-controlled acting,
        its :meth:`Record.wrong_top_score`)."""
        kappa = np.asarray(nonconformity, dtype=float)
        if self.act_risk is not None and kappa.size < self.min_records():
            raise InputError(f"{kappa.size} calibration records are too few for method "
                             f"{self.method!r} at {self._level()}: need at least {self.min_records()}")
        return self._artifact(self._fit(kappa, wrong_top), sha256, provenance)

    def _fit(self, kappa: np.ndarray, wrong_top: np.ndarray | None) -> GroupFit:
        n = kappa.size
        eps_hat = (self.set_epsilon if self.set_delta is None else
                   conditional_epsilon(n, self.set_epsilon, self.set_delta))
        qhat = conformal_quantile(kappa, eps_hat)
        if not math.isfinite(qhat):
            empty = int(np.sum(~np.isfinite(kappa)))
            raise InputError(f"{empty} of {n} calibration scenarios have no true option (truth "
                             f"{self.truth!r}), more than epsilon_hat={eps_hat:.4g} allows: no "
                             f"prediction set reaches {1 - self.set_epsilon:.4g}", field="epsilon")
        tau = None if self.act_risk is None else risk_threshold(wrong_top, self.act_risk, self.set_delta)
        return GroupFit(qhat=qhat, epsilon_hat=eps_hat, n=n, act_threshold=tau)

    def _artifact(self, fit: GroupFit, sha256: str, provenance: dict | None,
                  groups: dict[str, GroupFit] | None = None) -> CalibrationArtifact:
        guarantee = self._guarantee(fit.n, fit.epsilon_hat, fit.act_threshold)
        if groups is not None:
            sizes = ", ".join(f"{g} {f.n}" for g, f in groups.items())
            guarantee = (f"Mondrian, by meta.{self.by} ({len(groups)} groups, each calibrated on "
                         f"its own records: {sizes}). Within each group, with that group's "
                         f"records and thresholds: {self._guarantee(None, None, None)}")
        return CalibrationArtifact(
            qhat=fit.qhat, epsilon=self.epsilon, delta=self.delta, epsilon_hat=fit.epsilon_hat,
            n=fit.n, method=self.method, score_field=self.field, truth=self.truth,
            coverage_guarantee=guarantee, dataset_sha256=sha256, created_by=_package_version(),
            provenance=provenance, act_risk=self.act_risk, act_threshold=fit.act_threshold,
            by=self.by, groups=groups)

    def _guarantee(self, n: int | None, eps_hat: float | None, tau: float | None) -> str:
        """The guarantee in words; ``n`` None: of one Mondrian group (no figures of its own)."""
        option = ("an acceptable option" if self.truth == "plan" else
                  "an acceptable option that executes physically")
        scenarios = "the calibration scenarios" if n is None else f"the {n} calibration scenarios"
        sets = "calibration sets" if n is None else f"calibration sets of {n}"
        if self.act_risk is None:
            success = f"{1 - self.epsilon:.4g}"
            if self.delta is None:
                return (f"Marginal: over new scenarios and {sets} drawn from the same "
                        f"distribution, the prediction set contains {option} with "
                        f"probability at least {success}.")
            level = "" if eps_hat is None else f" (calibrated at eps_hat={eps_hat:.4g})"
            return (f"Dataset-conditional: with probability at least {1 - self.delta:.4g} over "
                    f"{scenarios}, the prediction set contains {option} for "
                    f"at least {success} of new scenarios from the same distribution{level}.")
        unacceptable = ("an option that is not acceptable" if self.truth == "plan" else
                        "an option that is not acceptable or does not execute physically")
        acts = ("it acts alone on the top option when its score is at least the group's tau"
                if n is None else
                "it never acts on the top score alone (no threshold passed the test), so it "
                "decides as KnowNo" if tau is None else
                f"it acts alone on the top option when its score is at least tau={tau:.4g}")
        alpha, cover = f"{self.act_risk:.4g}", f"{1 - self.set_epsilon:.4g}"
        if self.delta is None:
            return (f"Risk-controlled acting, marginal: {acts}. Over new scenarios and {sets} "
                    f"drawn from the same distribution, the robot acts alone on "
                    f"{unacceptable} at some step with probability at most {alpha} (conformal "
                    f"risk control), and otherwise asks with a prediction set that contains "
                    f"{option} with probability at least {cover}: task success is at least "
                    f"{1 - self.epsilon:.4g}.")
        level = "" if eps_hat is None else f"eps_hat={eps_hat:.4g}, "
        return (f"Risk-controlled acting, dataset-conditional: {acts}. With probability at least "
                f"{1 - self.delta:.4g} over {scenarios}, on new scenarios from "
                f"the same distribution the robot acts alone on {unacceptable} at some step in "
                f"at most {alpha} of them (Learn-then-Test, binomial p-values, at delta/2), and "
                f"otherwise asks with a prediction set that contains {option} for at least "
                f"{cover} of them ({level}at delta/2): task success is at least "
                f"{1 - self.epsilon:.4g}.")


def _with_delta(delta: float | None) -> str:
    return "" if delta is None else f" with delta={delta:g}"
