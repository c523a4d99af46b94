"""Independent tasks (one part, one sample) in this process, in local processes or on Ray.

:func:`run_tasks` calls ``fn(job)`` for every job and yields ``(index, result, error)`` as the
tasks finish (finish order; callers that write in input order sort by index). ``error`` is None
when ``fn`` returned, else a one-line description of what went wrong outside or inside ``fn``
(a task that raised, a worker process that died); the other tasks go on.

Backends (:class:`Backend`):

- ``workers=1``: in this process, one job after the other;
- ``workers=N``: ``N`` local processes (:class:`concurrent.futures.ProcessPoolExecutor`, spawn
  context, so a worker never inherits the parent's threads or locks);
- ``ray="local"`` or ``ray=ADDRESS``: Ray tasks of one CPU each on a Ray instance started here
  (``ray.init(num_cpus=...)``) or on the cluster at ``ADDRESS`` (the ``cluster`` extra; Ray is
  imported only then). Paths in the jobs must be readable by Ray's workers: on a cluster, on
  storage every node mounts; results come back to this process, which writes them.

Every backend runs each task with one thread per library (torch, OpenBLAS, OpenMP, numba), so
``N`` workers on ``N`` cores do not oversubscribe them and a task's floating-point results do
not depend on how many threads a backend would have given it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from paintnet.errors import InputError

log = logging.getLogger(__name__)

SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}
"""Set in every worker's environment before it imports numpy, torch or numba."""

Outcome = tuple[int, Any, "str | None"]


@dataclass(frozen=True)
class Backend:
    """Where tasks run: ``workers`` local processes (1: this process) or Ray (``ray``:
    ``"local"`` or a cluster address; ``workers`` is then the local instance's CPUs, None:
    all cores)."""

    workers: int | None = None
    ray: str | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and int(self.workers) < 1:
            raise InputError(f"--workers must be at least 1, got {self.workers}")
        if self.ray is not None and not str(self.ray).strip():
            raise InputError("--ray needs 'local' or a cluster address (host:port, ray://...)")
        if self.ray is not None:
            from paintnet.optional import require

            require("ray", "--ray")  # before anything is read or written

    @property
    def processes(self) -> int:
        return 1 if self.workers is None else int(self.workers)

    def describe(self) -> str:
        if self.ray == "local":
            n = self.workers or os.cpu_count() or 1
            return f"a local Ray instance of {n} CPU(s)"
        if self.ray:
            return f"the Ray cluster at {self.ray}"
        return "this process" if self.processes == 1 else f"{self.processes} local processes"


def _restore_env(saved: dict[str, str | None]) -> None:
    """Put back the environment variables ``saved`` holds (None: it was unset)."""
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def one_line(e: BaseException) -> str:
    """An exception as one line: paintnet's own errors as they are (``path: problem``), any other
    with its type."""
    from paintnet.errors import PaintNetError

    text = str(e) if isinstance(e, PaintNetError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split()) or type(e).__name__


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """This process's libraries at one thread for the duration (the in-process backend): the
    environment for torch and BLAS if not imported yet, torch where it is, and numba's parallel
    kernels through ``numba.set_num_threads`` (never its environment variable: numba refuses a
    different ``NUMBA_NUM_THREADS`` once its threads have started)."""
    import numba

    env = {k: v for k, v in SINGLE_THREAD_ENV.items() if k != "NUMBA_NUM_THREADS"}
    saved_env = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    torch = sys.modules.get("torch")
    torch_threads = torch.get_num_threads() if torch is not None else None
    numba_threads = numba.get_num_threads()
    if torch is not None:
        torch.set_num_threads(1)
    numba.set_num_threads(1)
    try:
        yield
    finally:
        _restore_env(saved_env)
        if torch is not None and torch_threads is not None:
            torch.set_num_threads(torch_threads)
        numba.set_num_threads(numba_threads)


def _call(fn: Callable[[Any], Any], job: Any) -> Any:
    """A task in a worker: torch (imported by an earlier task) at one thread, then ``fn``."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)
    return fn(job)


def _log_levels() -> dict[str, int]:
    """This process's levels of the root logger and of those set apart, for the workers."""
    names = ("", "paintnet", "trimesh", "matplotlib", "PIL", "numba")
    return {n: logging.getLogger(n).level for n in names}


def _init_worker(levels: dict[str, int]) -> None:
    logging.basicConfig(format="%(levelname)s %(name)s: %(message)s", force=True)
    for name, level in levels.items():
        logging.getLogger(name).setLevel(level)


def run_tasks(fn: Callable[[Any], Any], jobs: Sequence[Any], backend: Backend) -> Iterator[Outcome]:
    """Yield ``(index, fn(jobs[index]), None)`` or ``(index, None, error)`` per job as it finishes.

    ``fn`` must be importable (a module-level function, or a ``functools.partial`` of one) for
    the process and Ray backends."""
    if not jobs:
        return
    if backend.ray:
        yield from _run_ray(fn, jobs, backend)
    elif backend.processes == 1:
        with single_threaded():
            for i, job in enumerate(jobs):
                try:
                    yield i, fn(job), None
                except Exception as e:
                    yield i, None, one_line(e)
    else:
        yield from _run_processes(fn, jobs, backend.processes)


def _run_processes(
    fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int
) -> Iterator[Outcome]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    levels = _log_levels()
    saved_env = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)  # inherited by the workers spawned below
    try:
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(jobs)),
            mp_context=mp.get_context("spawn"),
            initializer=_init_worker,
            initargs=(levels,),
        )
        futures = {pool.submit(_call, fn, job): i for i, job in enumerate(jobs)}
    finally:
        _restore_env(saved_env)
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in sorted(done, key=futures.__getitem__):
                try:
                    yield futures[f], f.result(), None
                except BrokenProcessPool:
                    yield futures[f], None, "a worker process died (out of memory or killed?)"
                except Exception as e:
                    yield futures[f], None, one_line(e)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def ray_session(address: str, num_cpus: int | None = None) -> Iterator[Any]:
    """The ``ray`` module connected to ``address`` (``"local"``: a new instance of ``num_cpus``
    CPUs, None: all cores). An instance already initialised in this process is used as it is
    and left running; one started here is shut down at the end."""
    from paintnet.optional import require

    require("ray", "--ray")
    import ray

    if ray.is_initialized():
        yield ray
        return
    env = {"env_vars": dict(SINGLE_THREAD_ENV)}
    opts: dict[str, Any] = {
        "runtime_env": env,
        "logging_level": logging.WARNING,
        "include_dashboard": False,
    }
    if address == "local":
        ray.init(num_cpus=num_cpus or os.cpu_count() or 1, **opts)
    else:
        try:
            ray.init(address=address, **opts)
        except Exception as e:  # ConnectionError, ValueError, ... depending on the address
            raise InputError(
                f"cannot connect to the Ray cluster at {address}: {one_line(e)}"
            ) from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _run_ray(fn: Callable[[Any], Any], jobs: Sequence[Any], backend: Backend) -> Iterator[Outcome]:
    assert backend.ray is not None
    with ray_session(backend.ray, backend.workers) as ray:
        task = ray.remote(num_cpus=1, max_retries=0)(_call)
        fn_ref = ray.put(fn)
        refs = {task.remote(fn_ref, job): i for i, job in enumerate(jobs)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for r in done:
                try:
                    yield refs[r], ray.get(r), None
                except Exception as e:  # RayTaskError wraps fn's own exception
                    cause = getattr(e, "cause", None)
                    yield refs[r], None, one_line(cause if isinstance(cause, Exception) else e)
