"""Synthetic calibration records with known structure, for tests, examples and benchmarks.

Scores are Dirichlet draws over the labels; the true label is drawn from the scores
themselves (so the scores are calibrated), and a record has ``steps`` such steps.
"""
from __future__ import annotations

import numpy as np

from calibration.records import Record, Step


def synthetic_scores(n: int, n_labels: int, *, seed: int, concentration: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """``(probs (n x n_labels), true index (n,))`` with the true label drawn from ``probs``."""
    rng = np.random.default_rng(seed)
    probs = rng.dirichlet(np.full(n_labels, concentration), size=n)
    u = rng.random(n)[:, None]
    true = np.minimum((probs.cumsum(axis=1) < u).sum(axis=1), n_labels - 1)
    return probs, true


def synthetic_records(n: int, *, labels: str = "ABCDE", steps: int = 1, seed: int = 0,
                      multi_label: bool = False, not_listed: str | None = "E") -> list[Record]:
    """``n`` records; with ``multi_label`` a second true label is added to half the steps."""
    probs, true = synthetic_scores(n * steps, len(labels), seed=seed)
    rng = np.random.default_rng(seed + 1)
    records = []
    for i in range(n):
        rec_steps = []
        for t in range(steps):
            j = i * steps + t
            scores = {y: float(v) for y, v in zip(labels, probs[j])}
            true_labels = [labels[true[j]]]
            if multi_label and rng.random() < 0.5:
                extra = labels[int(rng.integers(len(labels)))]
                true_labels = sorted(set(true_labels) | {extra})
            rec_steps.append(Step(scores=scores, true=true_labels, not_listed=not_listed))
        records.append(Record(id=f"synthetic-{seed}-{i}", steps=rec_steps, meta={"setting": "synthetic"}))
    return records


def main() -> None:
    """``python -m calibration.synthetic --n 300 --seed 0 --out FILE``: write example records."""
    import argparse

    from calibration.atomic import atomic_write

    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("--n", type=int, default=300)
    p.add_argument("--steps", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    args = p.parse_args()
    with atomic_write(args.out) as f:
        for rec in synthetic_records(args.n, steps=args.steps, seed=args.seed):
            f.write(rec.to_json_line() + "\n")


if __name__ == "__main__":
    main()
