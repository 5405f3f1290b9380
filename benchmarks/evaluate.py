"""Benchmark ``knowno evaluate``: test scenarios judged per second, serial vs. processes,
and physics episodes per second, serial vs. processes vs. a local Ray.

Plan level (``--no-physics``) on synthetic multi-step records, without the plots' epsilon
sweep. Physics: the same PHYSICS_EPISODES executions (each acceptable option of the first
bimanual calibration records, replayed in the station: planning, simulation, the final
state) through the execution cache into a fresh directory on each executor; the verifier
is that every executor's final states reach the goal in the same runs. Prints one line
``evaluate: ...`` and one ``physics: ...`` (ratios against serial).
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
from knowno_drake.evaluate import evaluate  # noqa: E402
from knowno_drake.executors import make_executor  # noqa: E402
from knowno_drake.scenarios.io import read_tasks  # noqa: E402

METHODS = ("knowno", "simple", "nohelp")
N, CALIBRATE_ON, REPEATS = 3000, 500, 3
RECORDS = Path(__file__).resolve().parents[1] / "data" / "records"
PHYSICS_EPISODES = 8  # bimanual executions per physics run


def rate(records, kind: str, workers: int, calibrate_on: int, methods=METHODS,
         repeats: int = REPEATS) -> float:
    """Median judged (method, scenario) pairs per second over ``repeats`` fresh runs."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            evaluate(records, methods, calibrate_on=calibrate_on, epsilon=0.15, delta=None,
                     seed=0, out=out, executor=make_executor(kind, workers), plots=False)
            times.append(time.perf_counter() - t0)
    return len(methods) * (len(records) - calibrate_on) / sorted(times)[len(times) // 2]


def physics_tasks():
    """Each acceptable option of the first bimanual calibration records, as executions."""
    from knowno_drake.replay import label_action, record_branch, station_seed
    from knowno_drake.execute import ExecTask

    scenarios = {s.id: s for s in read_tasks(RECORDS / "bimanual-scenarios.jsonl",
                                                 setting="bimanual")}
    tasks = []
    for r in load_records(RECORDS / "bimanual-cal.jsonl"):
        s = scenarios[r.id]
        (actions, done), = record_branch(r, s)
        tasks += [ExecTask(s, (label_action(r.steps[0], actions, y, s, done),), station_seed(r))
                  for y in r.steps[0].true]
        if len(tasks) >= PHYSICS_EPISODES:
            return tasks[:PHYSICS_EPISODES]
    return tasks


def physics_rate(tasks, kind: str, workers: int) -> tuple[float, list[bool]]:
    """Episodes per second of one fresh run, and which runs reach the goal (the verifier)."""
    from knowno_drake.judge import goal_reached
    from knowno_drake.execute import ExecutionCache

    with tempfile.TemporaryDirectory() as out:
        cache = ExecutionCache(Path(out) / "executions.jsonl")
        executor = make_executor(kind, workers)
        t0 = time.perf_counter()
        cache.run(tasks, executor)
        elapsed = time.perf_counter() - t0
        return len(tasks) / elapsed, [goal_reached(t.task, t.actions, cache.state(t), t.seed) for t in tasks]


def main() -> None:
    records = synthetic_records(N, steps=3, seed=0)
    workers = os.cpu_count() or 1
    serial = rate(records, "serial", 1, CALIBRATE_ON)
    parallel = rate(records, "process", workers, CALIBRATE_ON)
    print(f"evaluate: no_physics_serial={serial:.0f}/s no_physics_process{workers}="
          f"{parallel:.0f}/s parallel_vs_serial={parallel / serial:.2f}x "
          f"n_test={N - CALIBRATE_ON} methods={len(METHODS)}")
    tasks = physics_tasks()
    contenders = [("serial", 1), ("process", workers)]
    try:
        import ray  # noqa: F401
        contenders.append(("ray", workers))
    except ImportError:
        pass
    rates, verdicts = {}, set()
    for kind, n in contenders:
        rates[kind], ok = physics_rate(tasks, kind, n)
        verdicts.add(tuple(ok))
    if len(verdicts) != 1:
        raise SystemExit(f"physics: executors disagree on the outcomes: {verdicts}")
    ray_part = (f" ray{workers}={rates['ray']:.3f}/s ray_vs_serial="
                f"{rates['ray'] / rates['serial']:.2f}x" if "ray" in rates else " ray=absent")
    print(f"physics: physics_episodes_per_s serial={rates['serial']:.3f}/s process{workers}="
          f"{rates['process']:.3f}/s process_vs_serial={rates['process'] / rates['serial']:.2f}x"
          f"{ray_part} episodes={len(tasks)} reached_goal={sum(verdicts.pop())}")


if __name__ == "__main__":
    main()
