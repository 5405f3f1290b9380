"""Calibrate-then-test evaluation of several methods over a grid of epsilons."""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from calibration.conformal import SCORE_FIELDS, min_calibration_size
from calibration.errors import InputError
from calibration.methods import EPSILON_METHODS, METHODS, judge, make_rule
from calibration.metrics import summarize
from calibration.records import Record


def split(records: Sequence[Record], *, calibrate_on: int, seed: int) -> tuple[list[Record], list[Record]]:
    """Seeded shuffle, then the first ``calibrate_on`` records calibrate and the rest test."""
    if not 0 < calibrate_on < len(records):
        raise InputError(f"calibrate-on must be between 1 and {len(records) - 1} "
                         f"for {len(records)} records, got {calibrate_on}")
    order = np.random.default_rng(seed).permutation(len(records))
    shuffled = [records[i] for i in order]
    return shuffled[:calibrate_on], shuffled[calibrate_on:]


def parse_methods(text: str) -> list[str]:
    methods = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"unknown method(s) {unknown or text!r}; choose from {', '.join(METHODS)}",
                         field="methods")
    return methods


def parse_epsilons(text: str) -> list[float]:
    """``"0.05,0.1"`` or ``"start:stop:step"`` (stop included)."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if step <= 0:
                raise ValueError
            values = list(np.round(np.arange(start, stop + step / 2, step), 10))
        else:
            values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"cannot read epsilons {text!r}: use 0.05,0.1 or start:stop:step",
                         field="epsilons") from None
    bad = [v for v in values if not 0 < v < 1]
    if bad or not values:
        raise InputError(f"epsilons must lie strictly between 0 and 1, got {bad or text!r}",
                         field="epsilons")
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
        results[method] = summary
    return results


def sweep(calibration: Sequence[Record], test: Sequence[Record], methods: Sequence[str],
          epsilons: Sequence[float], *, delta: float | None = None,
          progress: Callable[[], None] = lambda: None) -> list[dict]:
    """One flat row per (method, epsilon); epsilon-free methods are evaluated once.

    Conformal methods skip the epsilons the calibration set is too small for.
    """
    rows = []
    for method in methods:
        grid = epsilons if method in EPSILON_METHODS else epsilons[:1]
        for eps in grid:
            if method in SCORE_FIELDS and len(calibration) < min_calibration_size(eps, delta):
                progress()
                continue
            s = evaluate_methods(calibration, test, [method], epsilon=eps, delta=delta)[method]
            rows.append({
                "method": method, "epsilon": eps if method in EPSILON_METHODS else None,
                "task_success": s["task_success"]["value"], "plan_success": s["plan_success"]["value"],
                "set_size": s["set_size"], "help_rate": s["help_rate"]["value"],
                "help_rate_trial": s["help_rate_trial"]["value"],
                "coverage": s["coverage"]["value"] if s["coverage"] else None,
                "qhat": s.get("qhat"), "n_test": s["n"],
            })
            progress()
    return rows
