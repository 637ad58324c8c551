"""Where the cases run: one loop over batches against the concurrent.futures interface.

The embedded default is a `ProcessPoolExecutor` whose workers are forked from a fork server
that was started with BLAS threads set to 1 and has imported the runner once (so that a
worker, or a pool renewed after a crash, is ready at once); each worker ends itself if its
driver dies. The fork server keeps the environment the driver had when it first started a
pool (the fault-injection switch of `cases` included). Given a
scheduler address, a Dask distributed cluster through `Client(address).get_executor()`
(its nannies set BLAS threads to 1; the project must be importable on its workers).

Batches are sized from the measured time per case to about `target_batch_seconds`, never
so large that the last ones leave workers idle, and at most `in_flight_per_worker` batches
a worker are in flight. Batching changes no result: a case draws from its own seed.

A case that kills its worker (a segfault, the OOM killer, os._exit) breaks the process
pool (BrokenProcessPool: every batch in flight fails with it) or, on Dask, fails its batch
with KilledWorker after the scheduler's retries. Then no batch is submitted until the ones
in flight are in, the pool is renewed, and each failed batch is flown again one case at a
time, one in flight, so that the case that kills its worker is known: it is recorded as
`crashed` and the campaign goes on.
"""
from __future__ import annotations

import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

from .cases import crashed_rows, fly_batch
from .spec import CampaignSpec
from .store import ResultStore


class EngineError(RuntimeError):
    """The engine cannot fly cases at all (workers that die before flying any)."""


BLAS_THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def set_blas_threads() -> None:
    """BLAS threads 1 for this process's children (and for itself, if numpy is not loaded yet)."""
    os.environ.update(BLAS_THREADS)


def _end_with_driver(driver: int, parent: int) -> None:
    while True:
        time.sleep(0.5)
        try:
            os.kill(driver, 0)
        except ProcessLookupError:
            os._exit(0)
        if os.getppid() != parent:
            os._exit(0)


def _worker_start(driver: int) -> None:
    """In each pool worker: end with the driver (a SIGKILLed driver must not leave its workers running)."""
    threading.Thread(target=_end_with_driver, args=(driver, os.getppid()), daemon=True, name="driver-watch").start()


class ProcessPool:
    """The embedded engine: a process pool that is renewed when a worker dies."""

    kind = "process pool"
    crash_errors: tuple[type[BaseException], ...] = (BrokenProcessPool,)

    def __init__(self, workers: int | None = None, flyer: Callable = fly_batch):
        import multiprocessing

        self.flyer = flyer
        self.workers = workers or os.cpu_count() or 1
        set_blas_threads()
        self._context = multiprocessing.get_context("forkserver")
        self._context.set_forkserver_preload([fly_batch.__module__, "acls_control.runner"])
        self._executor = self._new()

    def _new(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.workers, mp_context=self._context, initializer=_worker_start,
                                   initargs=(os.getpid(),))

    def submit(self, spec: CampaignSpec, case_ids: Sequence[int]) -> Future:
        return self._executor.submit(self.flyer, spec, tuple(case_ids))

    def renew(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)
        self._executor = self._new()

    def close(self, cancel: bool = False) -> None:
        self._executor.shutdown(wait=not cancel, cancel_futures=cancel)

    def describe(self) -> dict:
        return {"engine": "process pool", "workers": self.workers}


class DaskPool:
    """A Dask distributed cluster reached at a scheduler address."""

    kind = "dask"

    def __init__(self, address: str, timeout: float | None = None, flyer: Callable = fly_batch):
        """`timeout`: s to reach the scheduler (None: Dask's own setting, distributed.comm.timeouts.connect,
        30 s unless the user's Dask configuration or DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT says otherwise)."""
        from distributed import Client, KilledWorker

        self.flyer = flyer
        self.address = address
        reach = {} if timeout is None else {"timeout": timeout}
        self.client = Client(address, set_as_default=False, **reach)
        self.crash_errors = (KilledWorker,)
        self._executor = self.client.get_executor(pure=False)    # a resubmitted batch is a new task
        threads = self.client.nthreads()
        self.workers = max(1, sum(threads.values()))
        self._hosts = sorted({w.split("://")[-1].rsplit(":", 1)[0] for w in threads})

    def submit(self, spec: CampaignSpec, case_ids: Sequence[int]) -> Future:
        return self._executor.submit(self.flyer, spec, tuple(case_ids))

    def renew(self) -> None:
        pass                     # the nanny restarts a dead worker; the cluster carries on

    def close(self, cancel: bool = False) -> None:
        self.client.close()

    def describe(self) -> dict:
        return {"engine": "dask", "scheduler": self.address, "workers": self.workers, "worker_hosts": self._hosts}


@dataclass
class BatchSizer:
    """Cases per batch for about `target_seconds` of work, from the worker-measured time of the cases so far."""

    workers: int
    target_seconds: float = 3.0
    fixed: int | None = None
    seconds_per_case: float | None = None
    _seen: int = 0

    def observe(self, cases: int, seconds: float) -> None:
        if cases and math.isfinite(seconds):
            total = (self.seconds_per_case or 0.0) * self._seen + seconds
            self._seen += cases
            self.seconds_per_case = total / self._seen

    def size(self, remaining: int) -> int:
        if self.fixed:
            return max(1, min(self.fixed, remaining))
        guess = 2 if not self.seconds_per_case else round(self.target_seconds / self.seconds_per_case)
        spread = math.ceil(remaining / (2 * self.workers))      # the tail still spreads over every worker
        return max(1, min(guess, spread, 5000, remaining))


@dataclass
class Tally:
    """Running counts over the landings written."""

    landings: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)

    def add(self, rows) -> None:
        for row in rows:
            self.landings += 1
            self.outcomes[row["outcome"]] = self.outcomes.get(row["outcome"], 0) + 1

    @property
    def failures(self) -> int:
        return sum(self.outcomes.get(k, 0) for k in ("error", "crashed", "aborted"))

    def postfix(self) -> dict:
        return {"wave-offs": self.outcomes.get("wave_off", 0), "failures": self.failures}


def fly_cases(spec: CampaignSpec, case_ids: Sequence[int], pool, store: ResultStore, batch_size: int | None = None,
              target_batch_seconds: float = 3.0, in_flight_per_worker: int = 2,
              on_rows: Callable[[list], None] | None = None) -> Tally:
    """Fly the cases on the pool, one result part per batch; returns the counts of what was written."""
    remaining = deque(case_ids)
    sizer = BatchSizer(pool.workers, target_batch_seconds, batch_size)
    in_flight = max(2, in_flight_per_worker * pool.workers)
    futures: dict[Future, list[int]] = {}
    suspects: list[list[int]] = []
    tally = Tally()
    flown = [False]          # has any worker flown a case in this run?

    def done(batch: list[int], rows: list) -> None:
        flown[0] = flown[0] or any(r["outcome"] != "crashed" for r in rows)
        store.write_part(spec, rows)
        sizer.observe(len(batch), sum(r["wall_time"] for r in rows if r["outcome"] != "crashed"))
        tally.add(rows)
        if on_rows is not None:
            on_rows(rows)

    try:
        while remaining or futures:
            while remaining and len(futures) < in_flight and not suspects:
                batch = [remaining.popleft() for _ in range(sizer.size(len(remaining)))]
                try:
                    futures[pool.submit(spec, batch)] = batch
                except pool.crash_errors:
                    suspects.append(batch)
            if futures:
                finished, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: futures[f][0]):
                    batch = futures.pop(future)
                    try:
                        rows = future.result()
                    except pool.crash_errors:
                        suspects.append(batch)
                        continue
                    done(batch, rows)
            if suspects and not futures:
                pool.renew()
                for batch in suspects:
                    done(batch, _isolate(spec, batch, pool, flown))
                suspects.clear()
    except BaseException:
        pool.close(cancel=True)
        raise
    return tally


def _isolate(spec: CampaignSpec, batch: list[int], pool, flown: list[bool]) -> list:
    """The batch flown one case at a time: the case whose worker dies gets `crashed` rows."""
    rows = []
    in_a_row = 0
    for case_id in batch:
        try:
            rows.extend(pool.submit(spec, [case_id]).result())
            flown[0], in_a_row = True, 0
        except pool.crash_errors as error:
            in_a_row += 1
            if not flown[0] and in_a_row >= 2:
                raise EngineError("the workers die before flying any case (a script that starts a campaign "
                                  "needs `if __name__ == '__main__':`, as multiprocessing requires)") from error
            rows.extend(crashed_rows(spec, case_id, f"the worker flying this case died ({type(error).__name__})"))
            pool.renew()
    return rows
