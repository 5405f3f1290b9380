"""Benchmark ``knowno evaluate``: test scenarios judged per second, serial vs. processes.

Plan level (``--no-physics``) on synthetic multi-step records, without the plots' epsilon
sweep; and physics: KnowNo's test scenarios of the collected bimanual records run as
episodes in the station (live MCQA with the embedded LLM, SQP planning, simulation, the
simulated human). Prints one line ``evaluate: ...`` (ratios against serial).
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calibration.records import load_records  # noqa: E402
from calibration.synthetic import synthetic_records  # noqa: E402
from knowno_drake.collect import backend_config  # noqa: E402
from knowno_drake.evaluate import evaluate  # noqa: E402
from knowno_drake.executors import make_executor  # noqa: E402
from knowno_drake.scenarios.io import read_scenarios  # noqa: E402

METHODS = ("knowno", "simple", "nohelp")
N, CALIBRATE_ON, REPEATS = 3000, 500, 3
RECORDS = Path(__file__).resolve().parents[1] / "data" / "records"
PHYSICS_TEST = 6  # bimanual episodes per physics run


def rate(records, kind: str, workers: int, calibrate_on: int, methods=METHODS,
         repeats: int = REPEATS, **physics) -> float:
    """Median judged (method, scenario) pairs per second over ``repeats`` fresh runs."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            evaluate(records, methods, calibrate_on=calibrate_on, epsilon=0.15, delta=None,
                     seed=0, out=out, executor=make_executor(kind, workers), plots=False,
                     chunk=1 if physics else None, **physics)
            times.append(time.perf_counter() - t0)
    return len(methods) * (len(records) - calibrate_on) / sorted(times)[len(times) // 2]


def physics_inputs():
    """Collected bimanual records that have a scenario file entry, and those scenarios."""
    scenarios = {s.id: s for s in read_scenarios(RECORDS / "bimanual-scenarios.jsonl",
                                                 setting="bimanual")}
    records = [r for r in load_records(RECORDS / "bimanual-cal.jsonl")
               if r.id in scenarios]
    return records, dict(scenarios=scenarios, backend=backend_config("embedded"))


def main() -> None:
    records = synthetic_records(N, steps=3, seed=0)
    workers = os.cpu_count() or 1
    serial = rate(records, "serial", 1, CALIBRATE_ON)
    parallel = rate(records, "process", workers, CALIBRATE_ON)
    real, physics = physics_inputs()
    cal = len(real) - PHYSICS_TEST
    phys_serial = rate(real, "serial", 1, cal, ("knowno",), 1, **physics)
    phys_parallel = rate(real, "process", workers, cal, ("knowno",), 1, **physics)
    print(f"evaluate: no_physics_serial={serial:.0f}/s no_physics_process{workers}="
          f"{parallel:.0f}/s parallel_vs_serial={parallel / serial:.2f}x "
          f"physics_serial={phys_serial:.3f}/s physics_process{workers}={phys_parallel:.3f}/s "
          f"physics_parallel_vs_serial={phys_parallel / phys_serial:.2f}x "
          f"n_test={N - CALIBRATE_ON} physics_n_test={PHYSICS_TEST} methods={len(METHODS)}")


if __name__ == "__main__":
    main()
