"""Where sweep points run: local processes (default) or a Dask cluster (issue 9).

Both executors run the same point function (:func:`generator.pipeline.sweep.run_point`) on the same
arguments, so records are identical whichever runs them: the worker checks the point,
writes its record atomically into the records directory as soon as it finishes and
returns it. A point whose check raises becomes an error record inside ``run_point``; what
reaches an executor as a failure is a *task* that could not finish -- a worker process that
died (``os._exit``, out of memory, a lost machine) and was not retried successfully. Such a
point yields an :class:`Outcome` with ``record=None`` and the reason, and the sweep reports
it as missing; every finished record is kept.

``local``: ``max(1, jobs)`` processes of a :class:`concurrent.futures.ProcessPoolExecutor`
(worker processes even for one job, so that Ctrl-C can stop a long stormpy call). A worker
that dies breaks the pool: the points that had not finished are reported missing, the
finished ones are kept. A local worker keeps freed memory in its heap
(:func:`keep_freed_memory`; ``HRC_NO_HEAP_TUNING`` set in the environment turns it off).

Ctrl-C and SIGTERM (``hrc`` raises :class:`generator.errors.Interrupted` for both, whatever
disposition it inherited): the workers ignore SIGINT and the caller terminates them at once
(local), or cancels the tasks and kills the cluster's worker processes (dask). A terminated
worker kills the PRISM JVMs it started and exits; one that cannot (inside a stormpy call)
is killed after ``STOP_GRACE`` seconds, its JVM dies with it (``PR_SET_PDEATHSIG``) and the
caller removes its PRISM folders. Workers also get SIGTERM when the caller dies. The
records finished before are on disk and a rerun reuses them.

``dask``: :mod:`dask.distributed`. Without a scheduler address a :class:`LocalCluster` of
``jobs`` worker processes (one thread each, under nannies that restart a dead worker) is
started for the sweep and closed after it. With ``scheduler="tcp://host:8786"`` the sweep
connects to a running cluster; its workers must import this package (same version) and see
the records directory at the same absolute path (a shared file system). Every point is one
task (``client.submit(run_point, spec, point, out_dir, force, pure=False)``), collected
with ``as_completed``. At most as many tasks are in flight as the cluster has worker
threads (a new one is submitted when one finishes): the scheduler then gives each idle
worker one task, so a worker that dies takes no other point with it (submitting every
point at once let the scheduler queue two points on one worker while the sweep was small,
and a dying worker then lost an innocent point). A task whose worker dies is rescheduled on another worker by the
scheduler up to ``distributed.scheduler.allowed-failures`` times (set to ``retries`` for the
local cluster; a remote scheduler uses its own setting, 3 by default), and a task that
raises is retried ``retries`` times (``submit(..., retries=)``).
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_RETRIES",
    "EXECUTORS",
    "HEAP_BLOCK",
    "HEAP_KEPT",
    "Outcome",
    "PointFn",
    "dask_client",
    "execute",
    "keep_freed_memory",
    "run_dask",
    "run_local",
]

import asyncio
import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from generator.engines.prism import process as prism_process
from generator.errors import SweepError
from generator.pipeline.records import Record

EXECUTORS = ("local", "dask")
DEFAULT_RETRIES = 2
PointFn = Callable[..., Record]
STOP_GRACE = 1.5  # seconds a terminated worker has to clean up before SIGKILL
_PR_SET_PDEATHSIG = 1
# glibc mallopt parameters: keep freed memory in the heap instead of returning it to the kernel
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
HEAP_KEPT = 64 << 20
"""Freed heap a worker keeps (glibc M_TRIM_THRESHOLD) instead of returning it to the kernel."""
HEAP_BLOCK = 16 << 20
"""Allocations below this come from the heap (M_MMAP_THRESHOLD), and the heap grows by at
least this much (M_TOP_PAD)."""


@dataclass(frozen=True)
class Outcome:
    """One point's result: its record, or (record None) why its task never finished."""

    point: Any
    record: Record | None
    failure: str | None = None


def execute(
    executor: str,
    fn: PointFn,
    spec: Any,
    pts: Sequence[Any],
    out_dir: Path,
    force: bool,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    retries: int = DEFAULT_RETRIES,
) -> Iterator[Outcome]:
    """Run ``fn(spec, point, out_dir, force)`` for every point; yield outcomes as they finish."""
    if executor == "local":
        if scheduler:
            raise SweepError(f"--scheduler {scheduler}: only with --executor dask")
        return run_local(fn, spec, pts, out_dir, force, jobs=jobs)
    if executor == "dask":
        return run_dask(fn, spec, pts, out_dir, force, jobs=jobs, scheduler=scheduler, retries=retries)
    raise SweepError(f"executor {executor!r}: expected one of {', '.join(EXECUTORS)}")


def _worker_init(parent: int) -> None:
    """Worker initializer. SIGINT is the parent's to handle (it terminates the workers);
    SIGTERM (from the parent, or from the kernel when the parent dies: PR_SET_PDEATHSIG)
    kills the PRISM JVMs this worker started, removes their folders and exits at once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_stop)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(128 + int(signal.SIGTERM))
    if os.environ.get("HRC_NO_HEAP_TUNING") is None:
        keep_freed_memory()


def keep_freed_memory() -> None:
    """Tune glibc's allocator for a sweep worker: a point allocates and frees tens of MB of
    arrays (Storm's build, the pass's step vectors), and with glibc's defaults the heap is
    trimmed after the pass and faulted in again by the next build: 4,300 page faults a
    point of the paper sweep (about 0.2 s of its 4.5 s). With up to HEAP_KEPT of freed heap
    kept, the worker faults in its memory once. Linux with glibc only; elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None)
        libc.mallopt(_M_MMAP_THRESHOLD, HEAP_BLOCK)
        libc.mallopt(_M_TRIM_THRESHOLD, HEAP_KEPT)
        libc.mallopt(_M_TOP_PAD, HEAP_BLOCK)


def _worker_stop(signum: int, frame: object) -> None:
    prism_process.kill_all()
    os._exit(128 + signum)


def run_local(
    fn: PointFn, spec: Any, pts: Sequence[Any], out_dir: Path, force: bool, *, jobs: int = 1
) -> Iterator[Outcome]:
    """Points in ``max(1, jobs)`` worker processes, also for one job: a long stormpy call
    cannot be interrupted inside the calling process, a worker process can be terminated
    (Ctrl-C: the workers are terminated at once, the finished records stay on disk)."""
    pool = cf.ProcessPoolExecutor(max_workers=max(1, int(jobs)), initializer=_worker_init, initargs=(os.getpid(),))
    interrupted = True
    try:
        futs = {pool.submit(fn, spec, pt, out_dir, force): pt for pt in pts}
        for fut in cf.as_completed(futs):
            try:
                outcome = Outcome(futs[fut], fut.result())
            except Exception as exc:  # the worker died (BrokenProcessPool): keep the rest
                outcome = Outcome(futs[fut], None, f"worker failed: {type(exc).__name__}: {exc}")
            yield outcome
        interrupted = False
    finally:
        if interrupted:  # KeyboardInterrupt, or the consumer stopped early
            _terminate(pool)
        else:
            pool.shutdown(wait=True)


def _terminate(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a process pool now: cancel queued points and kill the running workers."""
    # the executor has no public way to kill its workers before Python 3.14
    # (terminate_workers); its process table is the only handle on them
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    _stop(procs)


def _stop(procs: Sequence[Any], *, grace: float = STOP_GRACE) -> None:
    """SIGTERM to each process (a worker kills its PRISM JVMs and exits), SIGKILL to those
    still alive after ``grace`` seconds (one inside a stormpy call cannot run its handler),
    then remove the PRISM folders of all of them."""
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + grace
    for proc in procs:
        proc.join(timeout=max(0.0, deadline - time.monotonic()))
    for proc in procs:
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=1)
    for proc in procs:
        if proc.pid is not None:
            prism_process.remove_temp_dirs(proc.pid)


def _import_dask() -> tuple[Any, Any, Any, Any]:
    try:  # optional: the [cluster] extra; local sweeps never import it
        import dask
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise SweepError(
            f"--executor dask needs dask and distributed ({exc}); install them "
            "with: pip install -c requirements.lock -e '.[cluster]'"
        ) from None
    return dask, Client, LocalCluster, as_completed


@contextlib.contextmanager
def dask_client(
    *, jobs: int = 1, scheduler: str | None = None, retries: int = DEFAULT_RETRIES, timeout: float = 30.0
) -> Iterator[Any]:
    """A connected :class:`distributed.Client`: to ``scheduler``, or to a new LocalCluster."""
    dask, Client, LocalCluster, _ = _import_dask()
    cluster: Any = None
    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler, timeout=timeout))
            except (OSError, TimeoutError) as exc:
                raise SweepError(
                    f"--scheduler {scheduler}: cannot reach the Dask scheduler ({type(exc).__name__}: {exc})"
                ) from None
        else:
            # read by the scheduler when it starts (in this process): a task whose worker
            # dies is rescheduled `retries` times; one task per worker at a time, so a dying
            # worker takes no queued innocent point with it
            with dask.config.set(
                {"distributed.scheduler.allowed-failures": int(retries), "distributed.scheduler.worker-saturation": 1.0}
            ):
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=max(1, int(jobs)), threads_per_worker=1, processes=True, dashboard_address=None
                    )
                )
                client = stack.enter_context(Client(cluster))
        try:
            yield client
        except BaseException:
            if not scheduler:  # interrupted: the local workers stop now, not after their point
                from distributed.core import Status  # dask is optional (see _import_dask)

                for nanny in cluster.workers.values():
                    # a nanny restarts a worker that dies while it is "running"
                    nanny.status = Status.closing_gracefully
                _kill_children()
            raise


def _kill_children() -> None:
    """Terminate this process's multiprocessing children (a LocalCluster's workers)."""
    _stop(multiprocessing.active_children())


def run_dask(
    fn: PointFn,
    spec: Any,
    pts: Sequence[Any],
    out_dir: Path,
    force: bool,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    retries: int = DEFAULT_RETRIES,
) -> Iterator[Outcome]:
    _, _, _, as_completed = _import_dask()
    out_dir = Path(out_dir).absolute()  # workers may run elsewhere (shared FS)
    with dask_client(jobs=jobs, scheduler=scheduler, retries=retries) as client:
        pending = list(pts)
        futs: dict[Any, Any] = {}

        def top_up() -> list[Any]:
            """Submit points until as many are in flight as the cluster has threads."""
            new = []
            limit = max(1, _threads(client))
            while pending and len(futs) < limit:
                pt = pending.pop(0)
                fut = client.submit(fn, spec, pt, out_dir, force, pure=False, retries=retries)
                futs[fut] = pt
                new.append(fut)
            return new

        done = as_completed(top_up())
        try:
            for fut in done:
                pt = futs.pop(fut)
                try:
                    outcome = Outcome(pt, fut.result())
                except (Exception, asyncio.CancelledError) as exc:  # KilledWorker, lost cluster
                    outcome = Outcome(pt, None, f"task failed: {type(exc).__name__}: {exc}")
                fut.release()
                for new in top_up():
                    done.add(new)
                yield outcome
        finally:
            if futs:  # interrupted: do not leave work on the cluster
                client.cancel(list(futs))


def _threads(client: Any) -> int:
    """Worker threads the cluster has now (0 while no worker is connected)."""
    try:
        return sum(int(w.get("nthreads", 1)) for w in client.scheduler_info()["workers"].values())
    except (KeyError, TypeError, AttributeError, OSError):
        return 1
