"""Benchmark ``knowno evaluate``: test scenarios judged per second, serial vs. processes.

Plan level (``--no-physics``) on synthetic multi-step records, without the plots' epsilon
sweep. Physics episodes are not timed here: each runs live MCQA with the embedded LLM
(minutes per scenario on this machine), so their rate is the LLM's, which
``knowno collect`` reports. Prints one line ``evaluate: ...`` (ratio against serial).
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibration.synthetic import synthetic_records  # noqa: E402
from knowno_drake.evaluate import evaluate  # noqa: E402
from knowno_drake.executors import make_executor  # noqa: E402

METHODS = ("knowno", "simple", "nohelp")
N, CALIBRATE_ON, REPEATS = 3000, 500, 3


def rate(records, kind: str, workers: int) -> float:
    """Median judged (method, scenario) pairs per second over REPEATS fresh runs."""
    times = []
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            evaluate(records, METHODS, calibrate_on=CALIBRATE_ON, epsilon=0.15, delta=0.01,
                     seed=0, out=out, executor=make_executor(kind, workers), plots=False)
            times.append(time.perf_counter() - t0)
    return len(METHODS) * (len(records) - CALIBRATE_ON) / sorted(times)[len(times) // 2]


def main() -> None:
    records = synthetic_records(N, steps=3, seed=0)
    workers = os.cpu_count() or 1
    serial = rate(records, "serial", 1)
    parallel = rate(records, "process", workers)
    print(f"evaluate: no_physics_serial={serial:.0f}/s no_physics_process{workers}="
          f"{parallel:.0f}/s parallel_vs_serial={parallel / serial:.2f}x "
          f"n_test={N - CALIBRATE_ON} methods={len(METHODS)} steps=3")


if __name__ == "__main__":
    main()
