"""One way to run many independent tasks: local processes, or Ray tasks on a cluster.

Every long job of the project (the reproduction grid, training sweeps) is a
list of picklable task descriptions and one top-level function that runs a
task and returns a picklable result.  :func:`make_executor` picks where they
run; :meth:`Executor.map` yields ``(task, result)`` pairs as they finish, with a
progress bar, so the caller never depends on the order.

* ``LocalExecutor(workers=1)`` runs in this process (no start-up cost, easy to
  debug); ``workers > 1`` uses a process pool (``spawn``, so every worker
  imports the package itself and compiled kernels come from the on-disk cache);
  the tasks a dead worker left unfinished run again in a new pool.
* ``RayExecutor(address)`` submits each task as a Ray remote function to an
  existing cluster (``address="auto"`` or ``"ray://host:10001"``), or to a local
  Ray instance it starts (``address="local"``).  Ray is an optional extra:
  ``pip install "allocenvs[ray]"``.  A task whose worker dies (a node lost, a
  process killed) is run again, up to :data:`RAY_MAX_RETRIES` times (Ray's
  ``max_retries``); a task that raises is not retried.

A task that raises does not stop the others: ``map`` goes on with the rest and,
after the last one, raises :class:`TasksFailed`, which names each failed task
(its ``label``) and its exception, so the caller keeps every result it was given.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

from .tabular import progress

__all__ = [
    "RAY_MAX_RETRIES",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "TaskFailure",
    "TasksFailed",
    "add_executor_arguments",
    "default_workers",
    "make_executor",
    "task_label",
]

T = TypeVar("T")
R = TypeVar("R")

#: how many times a task whose worker died runs again (Ray's max_retries; the local pool's)
RAY_MAX_RETRIES = 3


def task_label(task: Any) -> str:
    """A task's name in messages: its ``label`` (RunSpec, RunConfig) or its repr."""
    label = getattr(task, "label", None)
    return str(label) if isinstance(label, str) else repr(task)


@dataclass
class TaskFailure:
    """One task that raised: the task, ``"ExceptionType: message"``, and the traceback text."""

    task: Any
    error: str
    traceback: str = ""

    @classmethod
    def of(cls, task: Any, exc: BaseException) -> TaskFailure:
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return cls(task, f"{type(exc).__name__}: {exc}", text)

    def __str__(self) -> str:
        return f"{task_label(self.task)}: {self.error}"


class TasksFailed(RuntimeError):
    """Raised by :meth:`Executor.map` after every other task finished: the tasks that raised.

    ``failures`` lists them (:class:`TaskFailure`); ``done`` is how many tasks
    finished, whose results ``map`` yielded before.
    """

    def __init__(self, failures: Sequence[TaskFailure], done: int) -> None:
        self.failures = list(failures)
        self.done = done
        lines = [f"{len(self.failures)} of {len(self.failures) + done} tasks failed "
                 f"({done} finished):"] + [f"  {f}" for f in self.failures]  # fmt: skip
        super().__init__("\n".join(lines))


def default_workers() -> int:
    """The machine's cores (those this process may use)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class Executor(Protocol):
    """Runs ``fn`` on every task; yields ``(task, result)`` as each finishes.

    A task that raises is kept aside and the others go on; after the last,
    ``map`` raises :class:`TasksFailed` naming the failed ones.
    """

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], desc: str = ""
    ) -> Iterator[tuple[T, R]]: ...

    def close(self) -> None: ...


#: one BLAS/OpenMP thread per worker process: the tasks are small and the processes are the
#: parallelism.  Two workers whose OpenBLAS each keeps two threads on a 2-core machine made
#: every run about 20 % slower (the grid: 79 s against 63 s with one thread each).
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Processes spawned inside inherit one BLAS thread (unless the user set the variables).

    The variables must be in the environment the child starts with: BLAS reads
    them when numpy loads, before any initializer of the pool runs.
    """
    added = [v for v in _THREAD_VARS if v not in os.environ]
    for var in added:
        os.environ[var] = "1"
    try:
        yield
    finally:
        for var in added:
            os.environ.pop(var, None)


def _exit_with_parent(parent: int) -> None:
    """A pool worker's initializer: end when the job's process dies (Linux).

    A job killed with SIGKILL cannot stop its pool; without this its workers
    would finish their task and linger.  ``prctl(PR_SET_PDEATHSIG, SIGTERM)``
    has the kernel send them SIGTERM then; elsewhere this does nothing.
    """
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - no prctl
        return
    if os.getppid() != parent:  # the job died before the call
        os._exit(1)


class LocalExecutor:
    """Tasks in this process (``workers=1``) or in a pool of ``workers`` processes.

    A worker process that dies (killed, out of memory) breaks the pool; the tasks
    it left unfinished run again in a new pool, up to ``max_retries`` times (as
    Ray's ``max_retries``), and then count as failed.
    """

    def __init__(self, workers: int | None = None, max_retries: int = RAY_MAX_RETRIES) -> None:
        n = default_workers() if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        if type(max_retries) is not int or max_retries < 0:
            raise ValueError(f"max_retries must be a non-negative integer, got {max_retries!r}")
        self.workers = n
        self.max_retries = max_retries
        self._pool: ProcessPoolExecutor | None = None

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], desc: str = ""
    ) -> Iterator[tuple[T, R]]:
        failures: list[TaskFailure] = []
        done = 0
        if self.workers == 1 or len(tasks) <= 1:
            for task in progress(tasks, total=len(tasks), desc=desc):
                try:
                    result = fn(task)
                except Exception as exc:
                    failures.append(TaskFailure.of(task, exc))
                    continue
                done += 1
                yield task, result
            if failures:
                raise TasksFailed(failures, done)
            return
        bar = iter(progress(range(len(tasks)), total=len(tasks), desc=desc))
        todo, retries = list(tasks), 0
        while todo:
            with _single_threaded_children():  # the workers start during the first submissions
                if self._pool is None:
                    ctx = multiprocessing.get_context("spawn")
                    self._pool = ProcessPoolExecutor(self.workers, mp_context=ctx,
                                                     initializer=_exit_with_parent,
                                                     initargs=(os.getpid(),))  # fmt: skip
                futures: dict[Future[R], T] = {self._pool.submit(fn, t): t for t in todo}
            pending, lost = set(futures), []
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    try:
                        result = f.result()
                    except BrokenProcessPool:  # a worker died: this task did not finish
                        lost.append(futures[f])
                        continue
                    except Exception as exc:  # the task raised
                        next(bar, None)
                        failures.append(TaskFailure.of(futures[f], exc))
                        continue
                    next(bar, None)
                    done += 1
                    yield futures[f], result
            todo = []
            if lost:  # a dead worker breaks the whole pool: its unfinished tasks go to a new one
                self.close()
                if retries < self.max_retries:
                    retries += 1
                    print(f"executor: a worker process died; {len(lost)} unfinished tasks run "
                          f"again in a new pool (retry {retries} of {self.max_retries})",
                          file=sys.stderr, flush=True)  # fmt: skip
                    todo = lost
                else:
                    gone = BrokenProcessPool(f"a worker process died {retries + 1} times")
                    failures += [TaskFailure.of(t, gone) for t in lost]
        next(bar, None)
        if failures:
            raise TasksFailed(failures, done)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class RayExecutor:
    """Tasks as Ray remote functions on a cluster (``address``) or a local Ray (``"local"``)."""

    def __init__(self, address: str, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError as exc:  # pragma: no cover - depends on the optional extra
            raise ImportError(
                'Ray is an optional extra: pip install "allocenvs[ray]" (or pip install ray)'
            ) from exc
        self._ray = ray
        if not ray.is_initialized():
            env = {"env_vars": {"OMP_NUM_THREADS": "1"}}
            if address == "local":
                ray.init(num_cpus=num_cpus or default_workers(), runtime_env=env,
                         include_dashboard=False, log_to_driver=False)  # fmt: skip
            else:
                ray.init(address=address, runtime_env=env, log_to_driver=False)
        self._started = address == "local"

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], desc: str = ""
    ) -> Iterator[tuple[T, R]]:
        ray = self._ray
        # a worker lost mid-task (node gone, process killed) runs the task again; an
        # exception of the task itself is not retried (retry_exceptions is off)
        remote = ray.remote(max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(fn)
        refs = {remote.remote(t): t for t in tasks}
        bar = iter(progress(range(len(refs)), total=len(refs), desc=desc))
        pending = list(refs)
        failures: list[TaskFailure] = []
        done = 0
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for ref in finished:
                next(bar, None)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # RayTaskError, or a worker lost past the retries
                    failures.append(TaskFailure.of(refs[ref], exc))
                    continue
                done += 1
                yield refs[ref], result
        next(bar, None)
        if failures:
            raise TasksFailed(failures, done)

    def close(self) -> None:
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()


def make_executor(workers: int | None = None, ray: str | None = None) -> Any:
    """``RayExecutor(ray)`` when ``ray`` is given, else ``LocalExecutor(workers)``."""
    if ray:
        return RayExecutor(ray, num_cpus=workers)
    return LocalExecutor(workers)


def _workers(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def add_executor_arguments(parser: argparse.ArgumentParser, workers: int | None = 1) -> None:
    """``--workers N`` (local processes; ``None``: the machine's cores) and ``--ray ADDRESS``,
    the options of every script that runs through :func:`make_executor`."""
    parser.add_argument(
        "--workers",
        type=_workers,
        default=workers,
        help=f"local processes (default: {workers or 'all cores, ' + str(default_workers())})",
    )
    parser.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help='run on a Ray cluster ("auto", "ray://host:port") or "local" instead',
    )
