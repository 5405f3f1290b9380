"""The paper's metrics over judged records, with Wilson score intervals."""
from __future__ import annotations

import math
from typing import Sequence

from calibration.methods import RecordOutcome

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95% by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _rate(hits: int, n: int) -> dict:
    lo, hi = wilson_interval(hits, n)
    return {"value": hits / n if n else float("nan"), "low": lo, "high": hi, "n": n}


def summarize(outcomes: Sequence[RecordOutcome], epsilon: float | None = None) -> dict:
    """Task and plan success, set size, help per step and per trial, deviation from 1-eps.

    Rates are ``{"value", "low", "high", "n"}`` (Wilson 95%); ``set_size`` is the mean
    over steps that have a set (None for methods without sets, such as Binary).
    """
    n = len(outcomes)
    steps = [d for o in outcomes for d in o.steps]
    sizes = [len(d.set) for d in steps if d.set is not None]
    task = sum(o.success for o in outcomes)
    out = {
        "n": n,
        "task_success": _rate(task, n),
        "plan_success": _rate(sum(o.plan_success for o in outcomes), n),
        "help_rate": _rate(sum(d.help for d in steps), len(steps)),
        "help_rate_trial": _rate(sum(o.help for o in outcomes), n),
        "set_size": sum(sizes) / len(sizes) if sizes else None,
    }
    covered = [o.covered for o in outcomes if o.covered is not None]
    out["coverage"] = _rate(sum(covered), len(covered)) if covered else None
    if epsilon is not None:
        ts = out["task_success"]
        target = 1.0 - epsilon
        out["deviation"] = {"value": ts["value"] - target, "low": ts["low"] - target,
                            "high": ts["high"] - target}
    return out


def summarize_by(outcomes: Sequence[RecordOutcome], groups: Sequence[str],
                 epsilon: float | None = None) -> dict[str, dict]:
    """:func:`summarize` of the outcomes of each group (``groups[i]`` is outcome i's), by
    group name in sorted order: conditional coverage, which the marginal guarantee hides."""
    return {g: summarize([o for o, k in zip(outcomes, groups) if k == g], epsilon)
            for g in sorted(set(groups))}
