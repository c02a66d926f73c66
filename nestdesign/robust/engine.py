"""Running batches of draws: dask.distributed (default), a plain process pool, or in-process.

``dask``: without a scheduler address a :class:`distributed.LocalCluster` of ``workers`` processes
(one thread each, a memory limit per worker, every socket on 127.0.0.1, no dashboard) starts and
stops with the run; with ``scheduler="tcp://host:8786"`` the run joins an existing cluster.  The
job is scattered to every worker once; each batch is one task with retries, keyed by its first
index, so a worker lost mid-run only costs the batches it held (the scheduler re-runs them
elsewhere) and results are collected by draw index, whatever order they come back in.

``processes``: :class:`concurrent.futures.ProcessPoolExecutor`, no dask needed.  ``serial``: in
this process (tests, debugging).

Batches: the batch size is chosen so that there are about eight batches per worker (at most 64
draws per batch): a draw costs ~0.3-1 s and a dask task ~1-5 ms, so the per-task overhead stays
far below 10 % while the progress bar still moves.
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import uuid
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Sequence

from nestdesign.errors import NestDesignError
from nestdesign.robust.evaluate import DrawOutcome, Job, evaluate_batch

__all__ = ["EngineInfo", "run_draws", "batches", "local_scheduler", "ENGINES", "DaskMissingError"]

ENGINES = ("dask", "processes", "serial")


class DaskMissingError(NestDesignError, ImportError):
    """dask.distributed is needed but not installed."""


@dataclass(frozen=True)
class EngineInfo:
    """Where the draws ran (recorded in the output)."""

    engine: str
    workers: int
    scheduler: str | None
    batch_size: int
    batches: int


def batches(indices: Sequence[int], workers: int, batch_size: int | None = None) -> list[list[int]]:
    """Split ``indices`` into consecutive batches (about eight per worker unless ``batch_size``)."""
    idx = list(indices)
    if not idx:
        return []
    size = batch_size or max(1, min(64, math.ceil(len(idx) / (8 * max(workers, 1)))))
    return [idx[i:i + size] for i in range(0, len(idx), size)]


def _progress(total: int, enabled: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn  # deferred: import cost

    return Progress(TextColumn("draws"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    disable=not enabled, transient=False)


def _collect(results: dict[int, DrawOutcome], batch_out: list[DrawOutcome]) -> int:
    for o in batch_out:
        results[int(o.index)] = o
    return len(batch_out)


def _distributed():
    try:  # optional dependency: imported only for the dask engine
        import distributed  # deferred: import cost
    except ImportError:
        raise DaskMissingError(
            "the dask engine needs dask.distributed: pip install 'nestdesign[dask]' "
            "(or run with --engine processes for a local process pool)"
        ) from None
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker"):
        logging.getLogger(name).setLevel(logging.ERROR)  # worker start/stop chatter is not the user's news
    return distributed


def _local_cluster(workers: int, memory_limit: str):
    """A LocalCluster of ``workers`` one-thread processes, every socket on 127.0.0.1, no dashboard
    (the scheduler's small HTTP endpoint, health and metrics, listens on 127.0.0.1 too)."""
    distributed = _distributed()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Port .* is already in use")  # it takes another port
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                        dashboard_address=None, memory_limit=memory_limit,
                                        silence_logs=logging.CRITICAL)  # a worker's heartbeat at shutdown is no error


#: seconds a LocalCluster gets to shut down before what is left of its processes is killed
CLOSE_TIMEOUT_S = 20.0


@contextmanager
def owned_local_cluster(workers: int, memory_limit: str = "auto"):
    """A LocalCluster (:func:`_local_cluster`) started and closed here.

    Closing waits at most :data:`CLOSE_TIMEOUT_S`: a nanny whose worker process was killed (the
    retry case of a lost worker) can wait on it forever, and a finished run must not hang.  After a
    failed or timed-out close, the processes the cluster started are killed.
    """
    _distributed()  # without dask[distributed]: the clear error, before psutil (which comes with it)
    import psutil  # deferred: comes with dask[distributed]

    me = psutil.Process()
    before = {p.pid for p in me.children(recursive=True)}
    cluster = _local_cluster(workers, memory_limit)
    try:
        yield cluster
    finally:
        try:
            cluster.close(timeout=CLOSE_TIMEOUT_S)
        except Exception:  # noqa: BLE001 - whatever a hung or broken shutdown raises: clean up below
            for proc in me.children(recursive=True):
                if proc.pid not in before:
                    with contextlib.suppress(psutil.Error):
                        if "resource_tracker" not in " ".join(proc.cmdline()):  # multiprocessing's own, shared
                            proc.kill()


@contextmanager
def local_scheduler(engine: str, workers: int | None, scheduler: str | None, memory_limit: str = "auto"):
    """Yield ``(engine, scheduler address)`` for several runs sharing one cluster: with the dask
    engine and no address a LocalCluster is started here and closed on exit."""
    if engine != "dask" or scheduler is not None:
        yield engine, scheduler
        return
    with owned_local_cluster(int(workers or os.cpu_count() or 1), memory_limit) as cluster:
        yield engine, cluster.scheduler_address


def _run_dask(job: Job, parts: list[list[int]], workers: int, scheduler: str | None, memory_limit: str,
              bar: Any, task: Any, results: dict[int, DrawOutcome]) -> int:
    distributed = _distributed()
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(owned_local_cluster(workers, memory_limit))
            client = distributed.Client(cluster)
        else:
            client = distributed.Client(scheduler, timeout="20s")
        with client:
            n_workers = len(client.scheduler_info().get("workers", {})) or workers
            job_f = client.scatter(job, broadcast=True, hash=False)
            run_id = uuid.uuid4().hex[:12]
            futs = [client.submit(evaluate_batch, job_f, p, key=f"nestdesign-mc-{run_id}-{p[0]}",
                                  retries=3, pure=False) for p in parts]
            for fut in distributed.as_completed(futs):
                bar.advance(task, _collect(results, fut.result()))
            return n_workers


#: one BLAS thread per worker process, as dask's nanny sets by default: a draw's matrices are tiny
#: (<= 10x10), and a multithreaded OpenBLAS spends ~100x the CPU of the work on them (a 7x7 expm:
#: 2.5 ms against 0.026 ms on this machine) on thread wake-ups, all the more on a loaded machine
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextmanager
def _single_thread_env():
    """Environment of newly spawned worker processes: one BLAS thread each."""
    old = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_processes(job: Job, parts: list[list[int]], workers: int, bar: Any, task: Any,
                   results: dict[int, DrawOutcome]) -> None:
    # spawned (not forked) so that each worker loads BLAS with SINGLE_THREAD_ENV
    with _single_thread_env(), ProcessPoolExecutor(max_workers=workers,
                                                   mp_context=multiprocessing.get_context("spawn")) as pool:
        futs = [pool.submit(evaluate_batch, job, p) for p in parts]
        try:
            for fut in as_completed(futs):
                bar.advance(task, _collect(results, fut.result()))
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def run_draws(job: Job, indices: Sequence[int], *, engine: str = "dask", workers: int | None = None,
              scheduler: str | None = None, batch_size: int | None = None, memory_limit: str = "auto",
              progress: bool = True) -> tuple[dict[int, DrawOutcome], EngineInfo]:
    """Evaluate draws ``indices`` of ``job``; returns outcomes by index and where they ran.

    Parameters
    ----------
    job : Job
    indices : sequence of int
    engine : {"dask", "processes", "serial"}
    workers : int, optional
        Local worker processes (default: the number of cores); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:8786``).
    batch_size : int, optional
        Draws per task (default: about eight tasks per worker).
    memory_limit : str
        Per-worker memory limit of the local dask cluster (``"auto"``: the machine's memory / workers).
    progress : bool
        Show a progress bar (rich) of draws done.
    """
    if engine not in ENGINES:
        raise NestDesignError(f"engine {engine!r}: expected one of {', '.join(ENGINES)}")
    if scheduler is not None and engine != "dask":
        raise NestDesignError(f"--scheduler needs the dask engine, found engine {engine!r}")
    workers = int(workers or os.cpu_count() or 1)
    if workers < 1:
        raise NestDesignError(f"workers: expected >= 1, found {workers}")
    parts = batches(indices, 1 if engine == "serial" else workers, batch_size)
    results: dict[int, DrawOutcome] = {}
    with _progress(len(indices), progress) as bar:
        task = bar.add_task("draws", total=len(indices))
        if engine == "dask":
            workers = _run_dask(job, parts, workers, scheduler, memory_limit, bar, task, results)
        elif engine == "processes":
            _run_processes(job, parts, workers, bar, task, results)
        else:
            workers = 1
            for p in parts:
                bar.advance(task, _collect(results, evaluate_batch(job, p)))
    missing = sorted(set(indices) - set(results))
    if missing:  # pragma: no cover - every engine either returns every batch or raises
        raise NestDesignError(f"{len(missing)} draws were lost (first: {missing[:5]})")
    size = len(parts[0]) if parts else 0
    return results, EngineInfo(engine, workers, scheduler, size, len(parts))
