"""Calibrate-then-test evaluation of several methods over a grid of epsilons."""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from calibration.conformal import ConformalCalibrator, _check_level
from calibration.errors import InputError
from calibration.methods import judge, make_rule
from calibration.metrics import summarize
from calibration.records import Record
from calibration.registry import METHODS


def split(records: Sequence[Record], *, calibrate_on: int, seed: int) -> tuple[list[Record], list[Record]]:
    """Seeded shuffle, then the first ``calibrate_on`` records calibrate and the rest test."""
    if not 0 < calibrate_on < len(records):
        raise InputError(f"must be between 1 and {len(records) - 1} for {len(records)} "
                         f"records, got {calibrate_on}", field="calibrate-on")
    order = np.random.default_rng(seed).permutation(len(records))
    shuffled = [records[i] for i in order]
    return shuffled[:calibrate_on], shuffled[calibrate_on:]


GRID_MAX_POINTS = 1000  # epsilons in one grid: a sweep costs one evaluation per point


def parse_names(text: str, field: str) -> list[str]:
    """A comma list of names: none empty, none twice."""
    names = [x.strip() for x in text.split(",")]
    if not text.strip() or not all(names):
        raise InputError(f"empty item in the comma list {text!r}", field=field)
    twice = sorted({x for x in names if names.count(x) > 1})
    if twice:
        raise InputError(f"{twice[0]!r} is listed twice in {text!r}", field=field)
    return names


def parse_methods(text: str) -> list[str]:
    """A comma list of METHODS, each once."""
    methods = parse_names(text, "methods")
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise InputError(f"unknown method(s) {unknown}; choose from {', '.join(METHODS)}",
                         field="methods")
    return methods


def parse_epsilons(text: str) -> list[float]:
    """``"0.05,0.1"`` or ``"start:stop:step"`` (stop included): at most GRID_MAX_POINTS
    distinct levels strictly between 0 and 1."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not all(math.isfinite(v) for v in (start, stop, step)) or step <= 0:
                raise ValueError
            if stop < start:
                raise InputError(f"the grid {text!r} is empty (stop < start)", field="epsilons")
            points = (stop - start) / step + 1  # about len(arange(start, stop + step/2, step))
            if not points <= GRID_MAX_POINTS:  # also inf, for a step of 1e-320
                count = f"{math.floor(points):,}" if math.isfinite(points) else "uncountably many"
                raise InputError(f"the grid {text!r} has {count} points; at most "
                                 f"{GRID_MAX_POINTS} (GRID_MAX_POINTS) are allowed", field="epsilons")
            values = list(np.round(np.arange(start, stop + step / 2, step), 10))
        else:
            values = [float(x) for x in parse_names(text, "epsilons")]
    except ValueError as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"cannot read epsilons {text!r}: use 0.05,0.1 or start:stop:step "
                         "(finite numbers, step > 0)", field="epsilons") from None
    bad = [v for v in values if not 0 < v < 1]
    if bad or not values:
        raise InputError(f"epsilons must lie strictly between 0 and 1, got {bad or text!r}",
                         field="epsilons")
    if len(values) > GRID_MAX_POINTS:
        raise InputError(f"{len(values)} epsilons; at most {GRID_MAX_POINTS} (GRID_MAX_POINTS) "
                         "are allowed", field="epsilons")
    if len(set(values)) != len(values):
        raise InputError(f"epsilons {text!r} repeat a value (the step is below the grid's "
                         "precision of 1e-10)" if ":" in text else
                         f"epsilons {text!r} repeat a value", field="epsilons")
    return [float(v) for v in values]


def evaluate_methods(calibration: Sequence[Record], test: Sequence[Record], methods: Sequence[str],
                     *, epsilon: float, delta: float | None = None) -> dict[str, dict]:
    """Metrics of each method on ``test``, conformal ones fitted on ``calibration``."""
    results = {}
    for method in methods:
        rule = make_rule(method, epsilon=epsilon, delta=delta, calibration=calibration)
        summary = summarize([judge(r, rule) for r in test], epsilon)
        if hasattr(rule, "artifact"):
            summary["qhat"] = rule.artifact.qhat
            summary["epsilon_hat"] = rule.artifact.epsilon_hat
            summary["act_threshold"] = rule.artifact.act_threshold
        results[method] = summary
    return results


def sweep(calibration: Sequence[Record], test: Sequence[Record], methods: Sequence[str],
          epsilons: Sequence[float], *, delta: float | None = None,
          progress: Callable[[], None] = lambda: None) -> list[dict]:
    """One flat row per (method, epsilon); epsilon-free methods are evaluated once.

    Conformal methods skip the epsilons the calibration set is too small for.
    """
    if delta is not None:
        delta = _check_level("delta", delta)
    rows = []
    for method in methods:
        m = METHODS[method]
        grid = epsilons if m.uses_epsilon else epsilons[:1]
        for eps in grid:
            if m.calibrated and len(calibration) < ConformalCalibrator(eps, delta, method).min_records():
                progress()
                continue
            s = evaluate_methods(calibration, test, [method], epsilon=eps, delta=delta)[method]
            rows.append({
                "method": method, "epsilon": eps if m.uses_epsilon else None,
                "task_success": s["task_success"]["value"], "plan_success": s["plan_success"]["value"],
                "set_size": s["set_size"], "help_rate": s["help_rate"]["value"],
                "help_rate_trial": s["help_rate_trial"]["value"],
                "coverage": s["coverage"]["value"] if s["coverage"] else None,
                "qhat": s.get("qhat"), "act_threshold": s.get("act_threshold"), "n_test": s["n"],
            })
            progress()
    return rows
