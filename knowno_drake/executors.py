"""Where the work of ``collect`` and ``evaluate`` runs: in-process, local processes, or Ray.

Every executor has one method, :meth:`run`, which applies a picklable top-level function
to each item and yields ``(index, result)`` as results finish (any order), so callers can
persist each result at once and order them afterwards: results are the same on every
executor because the functions are pure given their item.
"""
from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from calibration.errors import InputError

KINDS = ("serial", "process", "ray")


class SerialExecutor:
    """Run each item in this process, in order."""

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        for i, item in enumerate(items):
            yield i, fn(item)


class ProcessExecutor:
    """A pool of ``workers`` local processes (spawned: no state inherited from the parent)."""

    def __init__(self, workers: int):
        self.workers = workers

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        items = list(items)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(self.workers, max(1, len(items))),
                                 mp_context=ctx) as pool:
            pending = {pool.submit(fn, item): i for i, item in enumerate(items)}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield pending.pop(fut), fut.result()


class RayExecutor:
    """Tasks on a Ray cluster (``address``), or on a local Ray started with ``workers`` CPUs."""

    def __init__(self, workers: int, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise InputError("--executor ray needs Ray: pip install 'ray[default]'",
                             field="executor") from None
        self.ray = ray
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        remote = self.ray.remote(fn)
        pending = {remote.remote(item): i for i, item in enumerate(items)}
        while pending:
            done, _ = self.ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), self.ray.get(ref)


def make_executor(kind: str = "process", workers: int | None = None,
                  address: str | None = None):
    """The executor called ``kind``; ``workers`` defaults to the CPU count."""
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise InputError(f"must be at least 1, got {workers}", field="workers")
    if kind == "serial" or (kind == "process" and workers == 1):
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise InputError(f"unknown executor {kind!r} (known: {', '.join(KINDS)})", field="executor")
