"""What a Dask worker does for one run: the plan, the pipeline, and the run's row.

Plans: the runner computes each distinct plan once for the whole sweep (:func:`plan_task`,
one Dask task per distinct planning inputs; the runs depending on it receive it), so
planning is neither repeated per worker nor counted in a run's wall time. Without that
(a custom caller), the plan (A*, waypoints, smooth path) is cached per worker process on the
planning inputs (map, endpoints, safety, path options, and the current when the planner uses
it), and the map itself on the map inputs. :func:`warm_up` loads a worker's imports and
compiled kernels before its first run.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable

import numpy as np

from usvswarm.sweep.journal import RunStatus

#: Columns every row has, before the axis columns and the metrics.
BASE_COLUMNS = ("run_id", "seed_index", "seed")
STATUS_COLUMNS = ("status", "error", "wall_time_s", "success")


# --------------------------------------------------------------------------------------
# plan cache
def _planning_key(sc) -> tuple:
    """The scenario reduced to what the offline layer reads (map, endpoints, safety, current)."""
    uses_current = sc.planner.current_aware and sc.current.speed_mps > 0
    return (sc.map, sc.planner, sc.path,
            float(sc.guidance.speed_mps) if uses_current else None,
            tuple(map(float, sc.current.vector)) if uses_current else None,
            str(sc.base_dir))


@functools.lru_cache(maxsize=4)
def _cached_grid(map_section, base_dir):
    from usvswarm.pipeline import resolve_map

    return resolve_map(map_section, base_dir)


@functools.lru_cache(maxsize=16)
def _cached_plan(map_section, planner, path_section, speed_mps, current_vec, base_dir):
    from usvswarm.pipeline import plan_scenario
    from usvswarm.scenario import CurrentSection, Scenario

    guidance = Scenario().guidance
    if speed_mps is not None:
        guidance = dataclasses.replace(guidance, speed_mps=speed_mps)
    current = CurrentSection(*current_vec) if current_vec is not None else CurrentSection()
    sc = Scenario(map=map_section, planner=planner, path=path_section, guidance=guidance,
                  current=current, base_dir=base_dir)
    return plan_scenario(sc, grid=_cached_grid(map_section, base_dir))


def cached_plan(sc):
    """The plan of ``sc``, cached per process (``functools.lru_cache`` on the planning inputs:
    map, start, goal, safety, path options, current): A* is identical across seeds."""
    return _cached_plan(*_planning_key(sc))


def planning_key(sc) -> tuple:
    """The planning inputs of a scenario: runs with equal keys share one plan."""
    return _planning_key(sc)


def plan_task(sc):
    """The plan of ``sc`` (a Dask task), or the exception planning raised (the runs that
    depend on it record it as their error)."""
    try:
        return cached_plan(sc)
    except Exception as exc:  # noqa: BLE001 - becomes each dependent run's error row
        return exc


def warm_up(vehicle_models: tuple[str, ...] = ()) -> float:
    """Load a worker's imports and compiled kernels (numba caches) before its first run: a
    tiny open-water run per vehicle model (so no run is charged the worker's start-up).
    Returns the seconds it took."""
    t0 = time.perf_counter()
    _single_thread_numba()
    from usvswarm import pipeline
    from usvswarm.scenario import scenario_from_dict

    for model in vehicle_models:
        tiny = scenario_from_dict({
            "map": {"source": "open-water", "resolution_m": 2.0, "size_px": [40, 40]},
            # given waypoints: no A* here (plans are computed in their own tasks)
            "path": {"waypoints_m": [[10.0, 10.0], [70.0, 30.0]]},
            "initial": {"n_vehicles": 2, "spacing_m": 8.0},
            "vehicle": {"model": model},
            # correlated GNSS noise and a current: their code paths (scipy.signal) load too
            "sim": {"t_max_s": 2.0, "gps_noise_m": 0.5, "gps_noise_tau_s": 5.0},
            "current": {"east_mps": 0.05},
        }, "warm-up")
        pipeline.run_scenario(tiny, ".", write=False)
    return time.perf_counter() - t0


def run_pipeline(sc, run_dir: str | None = None, plan=None) -> dict:
    """The default run function: plan (given, else cached) + simulate + metrics, as
    ``run_scenario``.

    ``plan``: the run's plan (or the exception planning raised, re-raised here).
    ``plan_wall_time_s`` is the time this run spent getting its plan (near zero when given
    or cached). With ``run_dir`` the whole run folder is written by
    :func:`usvswarm.pipeline.run_scenario` (figures, report).
    """
    from usvswarm import pipeline

    if isinstance(plan, BaseException):
        raise plan
    t0 = time.perf_counter()
    plan = cached_plan(sc) if plan is None else plan
    t_plan = time.perf_counter() - t0
    if run_dir is not None:
        metrics = pipeline.run_scenario(sc, run_dir, overwrite=True, write=True,
                                        plan=plan).metrics
    else:
        metrics = pipeline.run_scenario(sc, ".", write=False, plan=plan).metrics
    metrics["plan_wall_time_s"] = t_plan
    return metrics


def _single_thread_numba() -> None:
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - a worker without threading layer still runs
        pass


# --------------------------------------------------------------------------------------
# rows
def metric_columns(metrics: dict) -> dict:
    """The row columns of ``metrics.json``: its scalars flat, ``per_vehicle`` summed.

    Nested tables become ``a.b`` keys; other lists are dropped. From ``per_vehicle`` the
    numeric fields are summed (``total_distance_m``, ``total_energy_proxy_m3ps2``) and booleans
    counted (``n_active_at_end``).
    """
    out: dict = {}

    def walk(d: dict, prefix: str):
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(v, key + ".")
            elif k == "per_vehicle" and isinstance(v, (list, tuple)):
                out.update(_aggregate_per_vehicle(v, prefix))
            else:
                if isinstance(v, np.generic):
                    v = v.item()
                if v is None or isinstance(v, (bool, int, float, str)):
                    out[key] = v

    walk(metrics, "")
    return out


def _aggregate_per_vehicle(items, prefix: str = "") -> dict:
    sums: dict = {}
    for item in items:
        if not isinstance(item, dict):
            continue
        for k, v in item.items():
            if k == "vehicle":
                continue
            if isinstance(v, (bool, np.bool_)):
                name = f"{prefix}n_{k}"
                sums[name] = sums.get(name, 0) + int(bool(v))
            elif isinstance(v, (int, float, np.integer, np.floating)) and v is not None:
                name = f"{prefix}total_{k}"
                sums[name] = sums.get(name, 0.0) + float(v)
    return sums


def is_success(metrics: dict) -> bool:
    """Arrived, no true separation within the collision distance (``collisions = 0``: no pair
    ever at or below ``outputs.collision_m``), no grounding (``groundings = 0``)."""
    return (bool(metrics.get("arrived")) and not metrics.get("collisions")
            and not metrics.get("groundings"))


def make_row(run, metrics: dict | None, wall_time_s: float, error: str = "") -> dict:
    """The journal row of a finished run (``metrics=None``: the run failed with ``error``).

    ``status`` is a :class:`RunStatus` and ``success`` a bool; the journal writes them."""
    row: dict = {"run_id": run.run_id, "seed_index": run.seed_index, "seed": run.seed}
    row.update(run.axis_columns())
    ok = metrics is not None
    row.update({"status": RunStatus.OK if ok else RunStatus.ERROR, "error": "" if ok else error,
                "wall_time_s": float(wall_time_s), "success": ok and is_success(metrics)})
    if ok:
        for k, v in metric_columns(metrics).items():
            if k not in BASE_COLUMNS:
                row[k] = v
    return row


def execute_run(run, run_fn: Callable | None = None, run_dir: str | None = None,
                plan=None) -> dict:
    """Run one sweep run and return its row; an exception becomes an error row (in a worker).

    ``plan``: the run's plan for the default pipeline (see :func:`plan_task`).
    ``wall_time_s`` is the run's whole wall time in the worker (plan lookup, simulation,
    metrics, row); ``sim_wall_time_s`` (from the metrics) the simulation's alone."""
    _single_thread_numba()
    fn = functools.partial(run_pipeline, plan=plan) if run_fn is None else run_fn
    t0 = time.perf_counter()
    try:
        metrics = fn(run.scenario) if run_dir is None else fn(run.scenario, run_dir)
        row = make_row(run, dict(metrics), 0.0)
    except Exception as exc:  # noqa: BLE001 - recorded in the row, the sweep goes on
        return make_row(run, None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    return row


__all__ = [
    "BASE_COLUMNS",
    "STATUS_COLUMNS",
    "cached_plan",
    "execute_run",
    "is_success",
    "make_row",
    "metric_columns",
    "plan_task",
    "planning_key",
    "run_pipeline",
    "warm_up",
]
