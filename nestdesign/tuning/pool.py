"""Worker processes for the independent local solves of a stage (an explicit pool object).

:class:`StartPool` is created and owned by the caller (:func:`nestdesign.tuning.tune`) and handed
to every stage.  With ``jobs > 1`` (and the ``fork`` start method available) each :meth:`map`
forks up to ``jobs`` processes that inherit the solver object as it is: nothing of the solver is
pickled, only the results travel back through a pipe.  The workers take the items one at a time
from a shared counter (a worker that finishes a short local solve takes the next start instead of
idling while another works through a fixed share).  Results are returned in input order and do
not depend on ``jobs`` or on which worker ran what (every solve is deterministic and independent).
"""

from __future__ import annotations

import multiprocessing
import traceback
from typing import Any, Callable, Sequence, TypeVar

from nestdesign.errors import NestDesignError, TuningError

__all__ = ["StartPool"]

T = TypeVar("T")
R = TypeVar("R")


def _run_queue(fn: Callable[[Any], Any], items: Sequence[Any], counter: Any, conn: Any) -> None:
    """Child process: take the next unclaimed item index from ``counter`` until none is left, run
    ``fn`` on each, and send the ``(index, result)`` pairs back."""
    try:
        out = []
        while True:
            with counter.get_lock():
                i = counter.value
                counter.value += 1
            if i >= len(items):
                break
            out.append((i, fn(items[i])))
        conn.send(("ok", out))
    except NestDesignError as exc:  # a user-facing error: re-raised as such in the parent
        conn.send(("raise", exc))
    except BaseException:  # noqa: BLE001 - any failure in the child is reported to the parent
        conn.send(("error", traceback.format_exc()))
    finally:
        conn.close()


class StartPool:
    """Run a function over independent items, in forked worker processes when ``jobs > 1``.

    Parameters
    ----------
    jobs : int
        Worker processes per :meth:`map` call (1: run in this process).
    """

    def __init__(self, jobs: int = 1) -> None:
        self.jobs = max(1, int(jobs))
        self.forks = 0  # worker processes started so far
        self._ctx = (multiprocessing.get_context("fork")
                     if "fork" in multiprocessing.get_all_start_methods() else None)

    @property
    def parallel(self) -> bool:
        """True when :meth:`map` can use worker processes."""
        return self.jobs > 1 and self._ctx is not None

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        """``[fn(x) for x in items]``, shared over at most ``jobs`` forked workers (each takes the next
        unclaimed item when it is free).

        Raises
        ------
        NestDesignError
            A worker raised one (re-raised here as it was, so it names its file and key path).
        TuningError
            A worker failed otherwise (the message carries its traceback).
        """
        items = list(items)
        n = min(self.jobs, len(items))
        if n <= 1 or self._ctx is None:
            return [fn(x) for x in items]
        counter = self._ctx.Value("i", 0)
        workers = []
        for _ in range(n):
            recv, send = self._ctx.Pipe(duplex=False)
            proc = self._ctx.Process(target=_run_queue, args=(fn, items, counter, send), daemon=True)
            proc.start()
            send.close()
            workers.append((proc, recv))
            self.forks += 1
        out: dict[int, Any] = {}
        errors: list[str] = []
        raised: list[NestDesignError] = []
        for proc, recv in workers:
            try:
                kind, payload = recv.recv()
            except EOFError:
                kind, payload = "error", f"worker {proc.pid} exited with code {proc.exitcode} without a result"
            recv.close()
            proc.join()
            if kind == "ok":
                out.update(payload)
            elif kind == "raise":
                raised.append(payload)
            else:
                errors.append(payload)
        if raised:  # the same error (file, key path and type) as a run in this process would raise
            raise raised[0]
        if errors:
            raise TuningError("a tuning worker process failed:\n" + errors[0])
        return [out[i] for i in range(len(items))]
