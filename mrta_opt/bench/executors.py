"""Where jobs run: in this process (``inline``), a local process pool (``local``, the default)
or a Ray cluster (``ray``, the optional ``[cluster]`` extra).

Each executor takes payloads and yields ``(payload, result)`` as jobs finish, in completion
order; the runner (parent process) is the only writer of the store.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures import TimeoutError as FuturesTimeout
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Iterable, Iterator

from mrta_opt.bench.worker import Payload, run_payload, watch_parent
from mrta_opt.budget import KILL, Overrun
from mrta_opt.errors import InputError

Result = dict[str, Any]


def _terminate(signum, frame) -> None:
    raise SystemExit(128 + signum)


def _died(p: Payload, why: str, what: str = "worker process died") -> Result:
    return {"index": p.index, "status": "error", "error": f"{what}: {why}"}


class InlineExecutor:
    """Runs jobs one by one in this process (debugging, and the runner-overhead baseline)."""

    name = "inline"
    workers = 1

    def run(self, payloads: Iterable[Payload]) -> Iterator[tuple[Payload, Result]]:
        for p in payloads:
            yield p, run_payload(p)

    def close(self) -> None:
        pass


class LocalExecutor:
    """A spawn-context process pool; each worker parses the instance text and loads the solver
    by name. A worker that dies (segfault, OOM kill) breaks the pool: the pool is rebuilt and
    the jobs that were in flight are retried one at a time, so only the culprit is recorded as
    an error. A job still running ``hard_factor × time_limit + hard_slack`` seconds after it
    started (a solver ignoring its budget; the defaults are :data:`mrta_opt.budget.KILL`) has its
    worker killed and is recorded as an error.
    Workers exit when this process dies (:func:`~mrta_opt.bench.worker.watch_parent`); while
    :meth:`run` runs in the main thread, SIGTERM ends it as ``SystemExit(143)``, and a run
    that ends by an exception (or is abandoned) kills its workers first."""

    name = "local"

    def __init__(self, workers: int | None = None, *, hard_factor: float = KILL.factor, hard_slack: float = KILL.slack):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.hard_factor = hard_factor
        self.hard_slack = hard_slack
        # spawn: solver libraries start threads (OR-Tools, HiGHS); forking after that is unsafe.
        self._ctx = multiprocessing.get_context("spawn")
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=self._ctx, initializer=watch_parent, initargs=(os.getpid(),)
        )
        return self._pool

    def _kill_workers(self) -> None:
        # A running call cannot be cancelled; killing the workers breaks the pool, which the
        # run loop handles like any worker death (rebuild, rerun the others alone).
        for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
            proc.kill()

    def _limit(self, p: Payload) -> float:
        return Overrun(self.hard_factor, self.hard_slack).allowed(p.time_limit)

    def _timed_out(self, p: Payload) -> Result:
        return _died(
            p,
            f"still running after {self._limit(p):g} s (time limit {p.time_limit:g} s); worker killed",
            "hard time limit exceeded",
        )

    def run(self, payloads: Iterable[Payload]) -> Iterator[tuple[Payload, Result]]:
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGTERM, _terminate) if main else None
        try:
            yield from self._run(payloads)
        except BaseException:  # SIGTERM, Ctrl-C, an error in the caller, or the caller gave up
            self._kill_workers()
            if self._pool is not None:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
            raise
        finally:
            if main:
                signal.signal(signal.SIGTERM, old)

    def _run(self, payloads: Iterable[Payload]) -> Iterator[tuple[Payload, Result]]:
        todo = iter(payloads)
        retry: deque[Payload] = deque()  # could not be submitted: the pool broke meanwhile
        suspects: deque[Payload] = deque()  # in flight when a worker died; rerun alone
        pool = self._pool or self._new_pool()
        inflight: dict[Any, Payload] = {}
        started: dict[Any, float] = {}
        window = 2 * self.workers
        while True:
            while not inflight and suspects:
                p = suspects.popleft()
                try:
                    res = pool.submit(run_payload, p).result(timeout=self._limit(p))
                except BrokenProcessPool as exc:
                    pool = self._new_pool()
                    yield p, _died(p, str(exc) or "pool broken")
                    continue
                except FuturesTimeout:
                    self._kill_workers()
                    pool = self._new_pool()
                    yield p, self._timed_out(p)
                    continue
                yield p, res
            broken = False
            while not suspects and len(inflight) < window:
                p = retry.popleft() if retry else next(todo, None)
                if p is None:
                    break
                try:
                    inflight[pool.submit(run_payload, p)] = p
                except BrokenProcessPool:
                    retry.appendleft(p)
                    broken = True
                    break
            if not inflight and not broken:
                if not suspects:
                    return
                continue
            if not broken:
                done, _ = wait(inflight, timeout=1.0, return_when=FIRST_COMPLETED)
                for fut in done:
                    p = inflight.pop(fut)
                    started.pop(fut, None)
                    try:
                        res = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        suspects.append(p)
                        continue
                    yield p, res
                if not broken:
                    now = time.monotonic()
                    for fut in inflight:
                        if fut not in started and fut.running():
                            started[fut] = now
                    over = [f for f in started if now - started[f] > self._limit(inflight[f])]
                    if over:
                        # "running" includes one call queued behind the busy workers, so only
                        # the oldest is surely the culprit; the others rerun alone.
                        hung = min(over, key=started.__getitem__)
                        p = inflight.pop(hung)
                        yield p, self._timed_out(p)
                        self._kill_workers()
                        broken = True
            if broken:
                suspects.extend(inflight.values())
                inflight.clear()
                started.clear()
                pool = self._new_pool()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor:
    """Ray tasks (one CPU each). Joins ``address`` when given, else uses the Ray instance this
    process already started, else starts a local one with ``workers`` CPUs. Remote nodes need
    the same mrta-opt (and solver packages) installed. The local executor's hard limit holds
    here too: a task still running ``hard_factor × time_limit + hard_slack`` seconds after it
    started is cancelled (``ray.cancel(force=True)`` kills its worker) and recorded as an error.
    A task counts as started once it is among the ``workers`` oldest in flight (Ray runs them
    in submission order as CPUs free up), so time queued behind busy workers is not charged."""

    name = "ray"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        *,
        hard_factor: float = KILL.factor,
        hard_slack: float = KILL.slack,
    ):
        self.hard_factor = hard_factor
        self.hard_slack = hard_slack
        try:
            import ray
        except ImportError:
            raise InputError("--executor", "ray is not installed (pip install 'mrta-opt[cluster]')") from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(num_cpus=max(1, int(workers or os.cpu_count() or 1)), **kw)
            self._started = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_retries=0)(run_payload)

    def _limit(self, p: Payload) -> float:
        return Overrun(self.hard_factor, self.hard_slack).allowed(p.time_limit)

    def run(self, payloads: Iterable[Payload]) -> Iterator[tuple[Payload, Result]]:
        ray = self._ray
        todo = iter(payloads)
        inflight: dict[Any, Payload] = {}  # in submission order
        started: dict[Any, float] = {}
        window = 2 * self.workers
        exhausted = False
        while True:
            while not exhausted and len(inflight) < window:
                p = next(todo, None)
                if p is None:
                    exhausted = True
                    break
                inflight[self._remote.remote(p)] = p
            if not inflight:
                return
            done, _ = ray.wait(list(inflight), num_returns=1, timeout=1.0)
            for ref in done:
                p = inflight.pop(ref)
                started.pop(ref, None)
                try:
                    yield p, ray.get(ref)
                except ray.exceptions.RayError as exc:  # worker crash or lost node: that job only
                    yield p, _died(p, f"{type(exc).__name__}: {str(exc)[:1000]}", "ray task failed")
            now = time.monotonic()
            for ref in list(inflight)[: self.workers]:
                started.setdefault(ref, now)
            for ref in [r for r, t in started.items() if now - t > self._limit(inflight[r])]:
                p = inflight.pop(ref)
                del started[ref]
                ray.cancel(ref, force=True)  # kills the worker process running it
                yield (
                    p,
                    _died(
                        p,
                        f"still running after {self._limit(p):g} s (time limit {p.time_limit:g} s); ray task cancelled",
                        "hard time limit exceeded",
                    ),
                )

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


def make_executor(name: str, workers: int | None = None, address: str | None = None):
    if name == "local":
        return LocalExecutor(workers)
    if name == "inline":
        return InlineExecutor()
    if name == "ray":
        return RayExecutor(workers, address)
    raise InputError("--executor", f"unknown executor {name!r} (known: local, inline, ray)")
