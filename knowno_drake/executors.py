"""Where the work of ``collect`` and ``evaluate`` runs: in-process, local processes, or Ray.

Every executor has one method, :meth:`run`, which applies a picklable top-level function
to each item and yields ``(index, result)`` as results finish (any order), so callers can
persist each result at once and order them afterwards: results are the same on every
executor because the functions are pure given their item.
"""
from __future__ import annotations

import multiprocessing
import os
import socket
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from calibration.errors import InputError

KINDS = ("serial", "process", "ray")
WORKERS_MAX = 256  # worker processes / Ray CPUs (the bound of --workers)
RAY_CONNECT_TIMEOUT_S = 5.0
RAY_CLIENT_PORT = 10001  # ray:// addresses without a port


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


def check_ray_address(address: str) -> None:
    """InputError unless ``address`` ("auto", "HOST:PORT" or "ray://HOST[:PORT]") is a TCP
    port that accepts a connection within RAY_CONNECT_TIMEOUT_S (Ray itself retries an
    unreachable cluster for minutes)."""
    if address == "auto":
        return
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = rest, str(RAY_CLIENT_PORT) if address.startswith("ray://") else ""
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"must be 'auto', HOST:PORT or ray://HOST[:PORT], got {address!r}",
                         field="ray-address")
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as e:
        reason = e.strerror or ("timed out" if isinstance(e, TimeoutError) else type(e).__name__)
        raise InputError(f"cannot reach the Ray cluster at {address} ({reason})",
                         field="ray-address") from None


class RayExecutor:
    """Tasks on a Ray cluster (``address``), or on a local Ray started with ``workers`` CPUs."""

    def __init__(self, workers: int, address: str | None = None):
        if address:
            check_ray_address(address)
        try:
            import ray
        except ImportError:
            raise InputError("--executor ray needs Ray: pip install 'ray[default]'",
                             field="executor") from None
        self.ray = ray
        if not ray.is_initialized():
            try:
                if address:
                    ray.init(address=address, log_to_driver=False)
                else:
                    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            except Exception as e:  # AuthenticationError, ConnectionError, version mismatch...
                where = f"the Ray cluster at {address}" if address else "a local Ray"
                raise InputError(f"cannot start {where} ({type(e).__name__}: "
                                 f"{str(e).splitlines()[0] if str(e) else 'no detail'})",
                                 field="ray-address" if address else "executor") from None

    def run(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        from ray.exceptions import RayTaskError

        remote = self.ray.remote(fn)
        pending = {remote.remote(item): i for i, item in enumerate(items)}
        while pending:
            done, _ = self.ray.wait(list(pending), num_returns=1)
            for ref in done:
                try:
                    result = self.ray.get(ref)
                except RayTaskError as e:  # the task's own error, as the other executors raise it
                    cause = getattr(e, "cause", None)
                    if isinstance(cause, Exception):
                        raise cause from None
                    raise
                yield pending.pop(ref), result


def make_executor(kind: str = "process", workers: int | None = None,
                  address: str | None = None):
    """The executor called ``kind``; ``workers`` defaults to the CPU count."""
    if workers is None:
        workers = min(os.cpu_count() or 1, WORKERS_MAX)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= WORKERS_MAX:
        raise InputError(f"must be an integer from 1 to {WORKERS_MAX} (WORKERS_MAX), got "
                         f"{workers!r}", field="workers")
    if address and kind != "ray":
        raise InputError("--ray-address needs --executor ray", field="ray-address")
    if kind == "serial" or (kind == "process" and workers == 1):
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise InputError(f"unknown executor {kind!r} (known: {', '.join(KINDS)})", field="executor")
