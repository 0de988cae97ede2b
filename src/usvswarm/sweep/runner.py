"""Running a sweep on Dask: the loopback local cluster (or a given scheduler / client),
submitting the runs, journaling their rows as they finish, and the ``usvswarm sweep`` CLI."""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from usvswarm.errors import ScenarioError
from usvswarm.sweep.journal import (
    Journal,
    RunStatus,
    folder_lock,
    load_runs,
    prepare_sweep_dir,
    row_status,
    sweep_fingerprint,
    write_parquet,
    write_run_scenarios,
)
from usvswarm.sweep.spec import (
    SweepSpec,
    dump_spec,
    load_base_scenario,
    load_example_sweep,
    load_sweep,
    plan_runs,
)
from usvswarm.sweep.worker import (
    BASE_COLUMNS,
    STATUS_COLUMNS,
    execute_run,
    make_row,
    plan_task,
    planning_key,
    warm_up,
)

DEFAULT_SWEEP_OUT = "usvswarm-sweep"
#: ``runs.parquet`` is rewritten after this many finished runs (and at the end).
PARQUET_EVERY = 10


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the folder, the number of runs and the outcome counts."""

    out_dir: Path
    n_runs: int
    n_submitted: int
    n_ok: int
    n_error: int
    n_success: int
    summary_html: Path | None
    wall_time_s: float
    #: the outcome per safety law (:func:`usvswarm.sweep.stats.law_table`) when the sweep
    #: has a ``safety`` axis, else empty
    laws: list[dict] = field(default_factory=list)
    #: the laws compared on the same runs (:func:`usvswarm.sweep.stats.paired_outcomes`)
    paired: list[dict] = field(default_factory=list)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def local_cluster(n_workers: int | None = None):
    """Loopback-only LocalCluster: one single-threaded worker process per core."""
    import logging
    import warnings

    from distributed import LocalCluster

    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    with warnings.catch_warnings():
        # the scheduler's health/metrics HTTP server moves off 8787 if another cluster has it
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        return LocalCluster(n_workers=n_workers or default_workers(), threads_per_worker=1,
                            processes=True, host="127.0.0.1", dashboard_address=None,
                            silence_logs=logging.ERROR, env=env)


def _quiet_shutdown() -> None:
    """Run on every worker of a cluster the sweep started, just before it closes: the
    loggers of distributed (and tornado's callbacks) to CRITICAL, so that a worker heartbeat
    racing the scheduler's shutdown prints no traceback after a sweep that went well
    (dask/distributed#7192). Errors while the sweep runs are logged as before."""
    import logging

    for name in ("distributed", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _progress_bar(total: int, initial: int, enabled: bool, name: str):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc=f"sweep {name}", dynamic_ncols=True)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path = DEFAULT_SWEEP_OUT,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    resume: bool = False,
    progress: bool = False,
    run_fn: Callable | None = None,
    summary: bool = True,
    parquet_every: int = PARQUET_EVERY,
    before_runs: Callable[[], None] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep on Dask and write the results folder.

    ``client``: an existing ``distributed.Client``; else ``scheduler`` (an address, used with
    ``Client(address)``); else a loopback :func:`local_cluster` of ``workers`` processes.
    ``run_fn(scenario) -> metrics dict`` (``run_fn(scenario, run_dir)`` with ``[run] figures``)
    replaces the pipeline, e.g. in tests; it must be picklable to the workers.
    ``before_runs()``: called once the sweep is planned and its folder prepared, just
    before the first run is submitted (not when a resume finds nothing left to run).
    """
    t_start = time.perf_counter()
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers {workers}: must be >= 1")
    base = load_base_scenario(spec)
    runs = plan_runs(spec, base)
    out = Path(out_dir)
    info = sweep_fingerprint(spec, base, runs)
    with folder_lock(out):
        return _run_locked(spec, out, runs, info, t_start, workers=workers, scheduler=scheduler,
                           client=client, resume=resume, progress=progress, run_fn=run_fn,
                           summary=summary, parquet_every=parquet_every,
                           before_runs=before_runs)


def _run_locked(spec, out, runs, info, t_start, *, workers, scheduler, client, resume, progress,
                run_fn, summary, parquet_every, before_runs) -> SweepResult:
    existing = prepare_sweep_dir(out, info, spec, resume)
    known = {r.run_id for r in runs}
    existing = [r for r in existing if r["run_id"] in known]
    columns = list(BASE_COLUMNS) + list(runs[0].axis_columns()) + list(STATUS_COLUMNS)
    journal = Journal(out / "runs.csv", existing, columns)
    todo = [r for r in runs if r.run_id not in journal.run_ids]
    if todo:
        if before_runs is not None:
            before_runs()
        _submit_and_collect(todo, journal, out, spec, workers=workers, scheduler=scheduler,
                            client=client, progress=progress, run_fn=run_fn,
                            parquet_every=parquet_every,
                            while_running=lambda: write_run_scenarios(out, runs))
    else:
        write_run_scenarios(out, runs)
    write_parquet(journal.path, out / "runs.parquet")
    summary_path = None
    laws: list[dict] = []
    paired: list[dict] = []
    if summary or "safety" in spec.axis_names:
        df = load_runs(journal.path)
    if "safety" in spec.axis_names:
        from usvswarm.sweep.stats import law_table, paired_outcomes

        laws = law_table(df)
        paired = paired_outcomes(df, spec.axis_names)
    if summary:
        from usvswarm.sweep.summary import write_sweep_summary

        summary_path = write_sweep_summary(out, df, spec.axis_names,
                                           dump_spec(spec), title=f"usvswarm sweep: {spec.name}",
                                           laws=laws, paired=paired)
    counts = journal.counts()
    return SweepResult(out, len(runs), len(todo), counts[RunStatus.OK], counts[RunStatus.ERROR],
                       journal.n_success(), summary_path, time.perf_counter() - t_start, laws,
                       paired)


def _connect(client, scheduler, workers):
    """(client, the client we opened or None, the cluster we started or None)."""
    from distributed import Client

    if client is not None:
        return client, None, None
    if scheduler:
        try:
            client = Client(scheduler)
        except OSError as exc:
            raise ScenarioError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        return client, client, None
    cluster = local_cluster(workers)
    client = Client(cluster)
    return client, client, cluster


def _warm_up_workers(client, todo) -> None:
    """:func:`warm_up` on every worker at once (``Client.run``), before any plan or run is
    submitted, so the plan tasks then spread over idle workers. A failure is ignored: it
    shows again in the runs."""
    models = tuple(sorted({r.scenario.vehicle.model.name.lower() for r in todo}))
    client.run(warm_up, models, on_error="return")


def _submit_plans(client, todo, token: str) -> dict:
    """One plan task per distinct planning inputs of ``todo``: {planning key: future}."""
    plans: dict = {}
    for run in todo:
        key = planning_key(run.scenario)
        if key not in plans:
            plans[key] = client.submit(plan_task, run.scenario, pure=False, priority=10,
                                       key=f"usvswarm-plan-{len(plans)}-{token}")
    return plans


def _submit_and_collect(todo, journal, out, spec, *, workers, scheduler, client, progress,
                        run_fn, parquet_every, while_running: Callable[[], None]) -> None:
    """Submit the runs, then (``while_running``, e.g. writing files) journal their rows as
    they finish. With the default pipeline the workers are warmed up first and each
    distinct plan is computed once, in its own task."""
    from distributed import as_completed

    client, own_client, own_cluster = _connect(client, scheduler, workers)
    counts = journal.counts()
    bar = _progress_bar(len(journal.rows) + len(todo), len(journal.rows), progress, spec.name)
    token = uuid.uuid4().hex[:8]
    try:
        plans: dict = {}
        if run_fn is None:
            _warm_up_workers(client, todo)
            plans = _submit_plans(client, todo, token)
        futures = {}
        for run in todo:
            run_dir = str((out / "runs" / run.run_id).resolve()) if spec.run.figures else None
            plan = plans.get(planning_key(run.scenario)) if plans else None
            fut = client.submit(execute_run, run, run_fn, run_dir, plan, pure=False,
                                key=f"usvswarm-sweep-{run.run_id}-{token}")
            futures[fut.key] = (fut, run)
        del plans  # the plans are released with their last run
        while_running()
        since_parquet = 0
        for fut in as_completed([f for f, _ in futures.values()]):
            run = futures.pop(fut.key)[1]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after retries
                row = make_row(run, None, float("nan"), f"{type(exc).__name__}: {exc}")
            fut.release()
            journal.append(row)
            counts[row_status(row)] += 1
            since_parquet += 1
            if since_parquet >= parquet_every:
                write_parquet(journal.path, out / "runs.parquet")
                since_parquet = 0
            if bar is not None:
                bar.set_postfix(done=counts[RunStatus.OK], failed=counts[RunStatus.ERROR],
                                refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if own_cluster is not None:
            try:
                own_client.run(_quiet_shutdown, on_error="ignore")
            except Exception:  # noqa: BLE001 - a cluster already gone needs no quieting
                pass
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


def run_sweep_cli(args, before_runs=None) -> int:
    """``usvswarm sweep``: parse the arguments, run the sweep, print one summary line (and,
    with a ``safety`` axis, the outcome table per law below it). ``before_runs``: as in
    :func:`run_sweep` (the CLI's first-run notice)."""
    import sys

    if args.example and args.sweep:
        raise ScenarioError("give SWEEP.toml or --example, not both")
    if not args.example and not args.sweep:
        raise ScenarioError("give SWEEP.toml or --example")
    if args.workers is not None and args.scheduler:
        raise ScenarioError("--workers applies to the local cluster; not with --scheduler")
    spec = load_example_sweep() if args.example else load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path(DEFAULT_SWEEP_OUT)
    progress = not getattr(args, "no_progress", False) and sys.stderr.isatty()
    res = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                    resume=bool(args.resume), progress=progress, before_runs=before_runs)
    total = res.n_ok + res.n_error
    rate = f"{res.n_success / total:.0%}" if total else "n/a"
    print(f"sweep {spec.name}: {res.n_runs} runs ({res.n_submitted} run now, {res.n_ok} ok, "
          f"{res.n_error} errors), success {rate}, {res.wall_time_s:.1f} s wall "
          f"-> {res.out_dir}/summary.html")
    if res.laws:  # both laws side by side on the same runs
        from usvswarm.viz.sweep_figures import law_table_text, paired_text

        for line in law_table_text(res.laws) + paired_text(res.paired):
            print("  " + line)
    return 0


__all__ = [
    "DEFAULT_SWEEP_OUT",
    "PARQUET_EVERY",
    "SweepResult",
    "default_workers",
    "local_cluster",
    "run_sweep",
    "run_sweep_cli",
]
