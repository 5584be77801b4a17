"""Running a Monte Carlo study's samples: in this process, or on Dask distributed.

Without a scheduler address the samples run on an embedded ``distributed.LocalCluster`` of
this machine (worker processes, one thread each: nothing to start by hand); with one, on the
existing cluster behind it (``tcp://host:8786``), unchanged. Either way:

- the :class:`~launchdiv_ros.core.montecarlo.StudyPlan` (the nominal vehicle, its uncertainty,
  and the expensive inputs no sample changes: the panel loads, the modal basis) is scattered to
  every worker once, and each task refers to it;
- the samples go in batches of consecutive indices, big enough that the scheduler's cost per
  task (about a millisecond) stays small against the batch (:func:`batch_size_for`); a sample
  that solves its own panels (a geometry or Mach input, a second or more) is a task of its own;
- the results are put back in sample order, so they are bit-identical whatever the number of
  workers, the batch size or the scheduler: a sample depends on the plan and its index only
  (core.montecarlo), never on where or after what it ran;
- a batch whose worker was lost (killed, out of memory) comes back as failed samples with their
  inputs (drawn again from the seed), never dropped.

Every worker must run the same launchdiv_ros (checked when the study starts) and should run the
same numpy, scipy and BLAS as this process: the digits of a result are those of the library and
the CPU's kernels, so a heterogeneous cluster reproduces a study to round-off, not bit for bit
(a mismatch of versions is reported in :class:`RunInfo`).
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import logging
import math
import os
import re
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.montecarlo import SampleResult, StudyPlan, analyse_batch, lost_sample
from launchdiv_ros.core.response import DEFAULT_METHOD

if TYPE_CHECKING:
    from launchdiv_ros.core.flight.trajectory import Trajectory
    from launchdiv_ros.core.montecarlo import StudySummary
    from launchdiv_ros.core.vehicle import Vehicle

#: A batch of structure-only samples aims at this many batches per worker (the last batches
#: balance the workers' ends) and at most MAX_BATCH samples (a few seconds).
BATCHES_PER_WORKER = 8
MAX_BATCH = 200
#: A sample along a trajectory runs a dozen or more boundaries (a few tenths of a second): a
#: smaller batch keeps the progress moving and the workers' ends balanced.
MAX_ENVELOPE_BATCH = 10
#: How long to wait for an existing scheduler to answer and to show a worker, s.
CONNECT_TIMEOUT_S = 10.0
#: The largest local cluster: a process per worker, each with its own interpreter (~150 MB).
MAX_LOCAL_WORKERS = 256
ADDRESS = re.compile(r"(tcp|tls|ucx|inproc)://[^\s/]+(:\d{1,5})?/?")
_PACKAGES = ("launchdiv_ros", "numpy", "scipy", "dask", "distributed")


@dataclass(frozen=True)
class RunInfo:
    """How a study ran (never part of its results).

    Attributes:
        engine: "serial" (this process), "local cluster" or the scheduler's address.
        workers: worker threads the samples ran on. samples: how many ran.
        batch_size: samples a task; batches: tasks.
        setup_s: starting or reaching the cluster and scattering the plan, s.
        compute_s: from the first task submitted to the last result, s. wall_s: all of it, s.
        mismatches: packages whose version on a worker differs from this process's.
    """

    engine: str
    workers: int
    samples: int
    batch_size: int
    batches: int
    setup_s: float
    compute_s: float
    wall_s: float
    mismatches: tuple[str, ...] = ()

    @property
    def samples_per_second(self) -> float:
        return math.nan if self.compute_s <= 0.0 else self.samples / self.compute_s

    def document(self) -> dict[str, object]:
        return {"engine": self.engine, "workers": self.workers, "samples": self.samples,
                "batch_size": self.batch_size, "batches": self.batches,
                "setup_s": self.setup_s, "compute_s": self.compute_s, "wall_s": self.wall_s,
                "samples_per_second": self.samples_per_second}


@dataclass(frozen=True)
class StudyRun:
    """The samples of a study in index order, and how they ran."""

    results: tuple[SampleResult, ...]
    info: RunInfo


def available_cores() -> int:
    """The cores this process may run on (its affinity, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def batch_size_for(plan: StudyPlan, samples: int, workers: int) -> int:
    """Samples a task: 1 when each solves its own panels, else about samples/(8 × workers),
    between 1 and MAX_BATCH (MAX_ENVELOPE_BATCH along a trajectory)."""
    if plan.panel_solve_per_sample:
        return 1
    largest = MAX_BATCH if plan.envelope is None else MAX_ENVELOPE_BATCH
    return max(1, min(largest, math.ceil(samples / (BATCHES_PER_WORKER * max(1, workers)))))


def _batches(samples: int, size: int) -> list[tuple[int, int]]:
    return [(start, min(start + size, samples)) for start in range(0, samples, size)]


def check_address(address: str) -> str:
    """A Dask scheduler address (``tcp://host:8786``): InputError naming --scheduler else."""
    if not isinstance(address, str) or not ADDRESS.fullmatch(address):
        raise InputError(f"--scheduler = {printable(repr(address))}: must be a Dask scheduler "
                         "address such as tcp://host:8786")
    return address


def run_serial(plan: StudyPlan, samples: int, *, batch_size: int | None = None,
               progress: Callable[[int, int], None] | None = None) -> StudyRun:
    """Every sample in this process, batch by batch (the same batches a cluster would run)."""
    start = time.perf_counter()
    size = batch_size or batch_size_for(plan, samples, 1)
    results: list[SampleResult] = []
    for first, stop in _batches(samples, size):
        results += analyse_batch(plan, first, stop)
        if progress is not None:
            progress(len(results), samples)
    elapsed = time.perf_counter() - start
    info = RunInfo("serial", 1, samples, size, len(_batches(samples, size)), 0.0, elapsed,
                   elapsed)
    return StudyRun(tuple(results), info)


@contextlib.contextmanager
def _environment_kept() -> Iterator[None]:
    """Put this process's environment back as it was on leaving. distributed's nanny writes
    its workers' settings (OMP_NUM_THREADS=1 and the other BLAS thread counts) into the
    environment of the process that starts the cluster; every process this one starts later
    (a graph's nodes) would inherit one BLAS thread and give other last bits than the same
    solve here."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        for key in set(os.environ) - set(saved):
            del os.environ[key]
        for key, value in saved.items():
            if os.environ.get(key) != value:
                os.environ[key] = value


def local_cluster(workers: int) -> Any:
    """The embedded cluster: ``workers`` processes of one thread each (a sample is
    single-threaded numpy, and processes keep the GIL out of it), on this machine only. This
    process's environment is left as it was (see :func:`_environment_kept`)."""
    import distributed

    if not 1 <= workers <= MAX_LOCAL_WORKERS:
        raise InputError(f"--workers = {workers}: must be in [1, {MAX_LOCAL_WORKERS}]")
    with _environment_kept():
        return _new_local_cluster(distributed, workers)


def _new_local_cluster(distributed: Any, workers: int) -> Any:
    return distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True,
        # Its HTTP server on a free port: the default 8787 may be another cluster's.
        dashboard_address=":0",
        # What goes wrong reaches the study through its futures (a lost worker's batch comes
        # back as failed samples); the cluster's own logs would only add tracebacks on stderr,
        # such as a worker's last heartbeat racing the scheduler's close on a loaded machine.
        silence_logs=logging.CRITICAL)


def run_dask(plan: StudyPlan, samples: int, *, scheduler: str | None = None,
             workers: int | None = None, batch_size: int | None = None,
             progress: Callable[[int, int], None] | None = None) -> StudyRun:
    """The samples on Dask: an embedded LocalCluster of ``workers`` processes (default: this
    machine's cores) or the existing cluster at ``scheduler``."""
    import distributed

    begin = time.perf_counter()
    if scheduler is None:
        cluster = local_cluster(workers or available_cores())
        engine = "local cluster"
        try:
            client = distributed.Client(cluster)
        except BaseException:
            cluster.close()
            raise
    else:
        cluster = None
        engine = check_address(scheduler)
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as err:
            raise InputError(f"--scheduler {printable(scheduler)}: cannot reach the Dask "
                             f"scheduler ({printable(str(err) or type(err).__name__, 200)})"
                             ) from None
    try:
        return _run_on(client, plan, samples, engine, batch_size, progress, begin)
    finally:
        with _environment_kept():  # a worker its nanny restarted wrote it again
            client.close()
            if cluster is not None:
                cluster.close()


def _worker_versions(client: object) -> tuple[int, tuple[str, ...]]:
    """(worker threads, packages whose version differs on some worker); InputError when a
    worker lacks launchdiv_ros or runs another version of it."""
    import distributed

    assert isinstance(client, distributed.Client)
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise InputError(f"the Dask cluster has no worker (waited {CONNECT_TIMEOUT_S:g} s)"
                         ) from None
    mismatches = []
    for package in _PACKAGES:
        here = importlib.metadata.version(package)
        try:
            there = client.run(importlib.metadata.version, package)
        except importlib.metadata.PackageNotFoundError:
            raise InputError(f"a Dask worker has no {package} installed: install "
                             "launchdiv_ros on every worker") from None
        other = sorted({v for v in there.values() if v != here})
        if other and package == "launchdiv_ros":
            raise InputError(f"Dask workers run launchdiv_ros {', '.join(other)}, this is {here}"
                             ": run the same version everywhere")
        if other:
            mismatches.append(f"{package} {', '.join(other)} on a worker, {here} here")
    return sum(client.nthreads().values()), tuple(mismatches)


def _run_on(client: object, plan: StudyPlan, samples: int, engine: str,
            batch_size: int | None, progress: Callable[[int, int], None] | None,
            begin: float) -> StudyRun:
    import distributed

    assert isinstance(client, distributed.Client)
    threads, mismatches = _worker_versions(client)
    size = batch_size or batch_size_for(plan, samples, threads)
    batches = _batches(samples, size)
    # One copy of the plan on every worker, before any task needs it: each task then carries a
    # reference, not the loads and the basis again.
    [shared] = client.scatter([plan], broadcast=True, hash=False)
    token = uuid.uuid4().hex[:12]
    started = time.perf_counter()
    futures = {client.submit(analyse_batch, shared, first, stop, pure=False,
                             key=f"launchdiv-montecarlo-{token}-{first}"): (first, stop)
               for first, stop in batches}
    results: dict[int, SampleResult] = {}
    for future in distributed.as_completed(futures):
        first, stop = futures[future]
        try:
            batch = future.result()
        except Exception as err:
            reason = f"the worker running samples {first}…{stop - 1} was lost: " \
                     f"{type(err).__name__}: {err}"
            batch = [lost_sample(plan, index, reason) for index in range(first, stop)]
        for result in batch:
            results[result.index] = result
        future.release()
        if progress is not None:
            progress(len(results), samples)
    end = time.perf_counter()
    info = RunInfo(engine, threads, samples, size, len(batches), started - begin,
                   end - started, end - begin, mismatches)
    return StudyRun(tuple(results[k] for k in range(samples)), info)


def run_study(plan: StudyPlan, samples: int, *, scheduler: str | None = None,
              workers: int | None = None, batch_size: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> StudyRun:
    """Run ``samples`` samples of ``plan``: ``workers`` = 0 in this process (no Dask), else on
    Dask (see the module docstring). ``progress(done, total)`` counts finished samples."""
    if workers == 0:
        if scheduler is not None:
            raise InputError("--workers 0 runs in this process: give no --scheduler with it")
        return run_serial(plan, samples, batch_size=batch_size, progress=progress)
    if scheduler is not None and workers is not None:
        raise InputError("--workers sizes the local cluster; an existing cluster "
                         "(--scheduler) has its own workers")
    return run_dask(plan, samples, scheduler=scheduler, workers=workers,
                    batch_size=batch_size, progress=progress)


@dataclass(frozen=True, eq=False)
class Study:
    """A finished study: its ``plan``, how its samples ran (``run``) and its ``summary``
    (core.montecarlo.StudySummary, whose ``document()`` is the JSON)."""

    plan: StudyPlan
    run: StudyRun
    summary: StudySummary


def run_montecarlo(vehicle: Vehicle, samples: int, *, seed: int = 0,
                   scheduler: str | None = None, workers: int | None = None,
                   resolution: str = "default", method: str = DEFAULT_METHOD,
                   aero_damping: bool | None = None, threshold_percent: float | None = None,
                   batch_size: int | None = None, settings: dict[str, Any] | None = None,
                   progress: Callable[[int, int], None] | None = None,
                   solve_progress: Callable[[int, int], None] | None = None,
                   trajectory: Trajectory | None = None, points: int | None = None,
                   refine: int | None = None, trajectory_sha256: str | None = None) -> Study:
    """A whole study of ``vehicle`` (which carries an uncertainty section): the shared inputs,
    ``samples`` samples (see :func:`run_study`), the summary (margins in percent,
    ``threshold_percent`` too). ``settings`` adds entries to the summary's settings (the
    source file's name and digest, say); ``progress(done, total)`` counts finished samples,
    ``solve_progress`` the shared panel solve's influence rows (the Mach grid's node solves
    with a trajectory). With ``trajectory`` each sample runs the envelope along it at about
    ``points`` flight times and ``refine`` refinement evaluations (core.montecarlo)."""
    from launchdiv_ros.core import limits
    from launchdiv_ros.core.montecarlo import (
        DEFAULT_ENVELOPE_POINTS,
        DEFAULT_ENVELOPE_REFINE,
        make_plan,
        summarise_study,
    )
    from launchdiv_ros.core.uncertainty import check_seed

    if isinstance(samples, bool) or not isinstance(samples, int) or \
            not 1 <= samples <= limits.MAX_MONTE_CARLO_SAMPLES:
        raise InputError(f"--samples = {samples!r}: must be an integer in "
                         f"[1, {limits.MAX_MONTE_CARLO_SAMPLES}]")
    if vehicle.uncertainty is not None:  # make_plan names the missing section
        inputs = len(vehicle.uncertainty.inputs)
        if samples * inputs > limits.MAX_STUDY_VALUES:
            raise InputError(f"--samples = {samples}: × {inputs} inputs is "
                             f"{samples * inputs:.3g} drawn numbers; at most "
                             f"{limits.MAX_STUDY_VALUES:.0e} (held in memory and in the table)")
    if scheduler is not None:
        check_address(scheduler)
    plan = make_plan(vehicle, check_seed(seed), resolution=resolution, method=method,
                     aero_damping=aero_damping, progress=solve_progress,
                     trajectory=trajectory,
                     points=DEFAULT_ENVELOPE_POINTS if points is None else points,
                     refine=DEFAULT_ENVELOPE_REFINE if refine is None else refine,
                     trajectory_sha256=trajectory_sha256)
    run = run_study(plan, samples, scheduler=scheduler, workers=workers, batch_size=batch_size,
                    progress=progress)
    summary = summarise_study(plan, run.results, threshold_percent=threshold_percent,
                              settings=settings)
    return Study(plan, run, summary)
