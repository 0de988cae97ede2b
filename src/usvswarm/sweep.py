"""Monte-Carlo sweeps on Dask: a base scenario x a cartesian product of axes x seeds.

A sweep file (TOML, strictly validated like a scenario)::

    name = "example"
    base = "portsmouth"          # built-in scenario name or a scenario TOML (relative to here)
    seeds = 3                    # seeds per axis point
    root_seed = 42
    [axes]                       # every axis optional; each a list
    n_vehicles = [2, 5, 10]
    current_speed_mps = [0.0, 0.1, 0.2]
    current_direction_deg = [90.0]   # where the current flows TO, deg clockwise from north
    [run]
    t_max_s = 1800.0             # optional override of sim.t_max_s
    figures = false              # true: every run also writes DIR/runs/<run_id>/ with figures

Runs are the cartesian product of the given axes (in the order of :class:`SweepAxes`'
fields, the last axis varying fastest) times the seed indices ``k = 0..seeds-1`` (fastest of
all). ``run_id`` is ``"r%04d"`` of the position in that order, so a sweep file always maps a
run id to the same axis values and seed. The seed of index ``k`` is
``SeedSequence([root_seed, k]).generate_state(1)[0]``, the *same* at every axis point: common
random numbers, so differences between axis points are not masked by different noise draws.

Each run executes in a Dask worker and yields one row (run id, axis values, seed, every scalar
of ``metrics.json``, per-vehicle distance and energy summed, wall time, status, error). Rows
are appended to ``DIR/runs.csv`` as they finish (the journal: a killed sweep loses no finished
run), ``DIR/runs.parquet`` is rewritten atomically every few runs, and ``DIR/summary.html`` +
``DIR/figures/`` are written at the end. ``resume=True`` runs only the run ids missing from the
journal (rows recorded as errors are not re-run). ``DIR/sweep.json`` holds the resolved base
scenario, the run table and a fingerprint: a non-empty DIR of another sweep is refused, one
of the same sweep needs ``--resume``; an ``flock`` keeps two sweeps out of one folder.

A run *succeeds* when it arrived with no collision and no grounding; a run that raised is
recorded with ``status = "error"`` (type and message) and counts as not successful. The plan
(A*, waypoints, smooth path) is cached per worker process on the planning inputs, so the
seeds and the swarm axes of one map/route/current share one A* search.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import functools
import hashlib
import io
import itertools
import json
import math
import os
import time
import tomllib
import uuid
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usvswarm.config import from_dict, to_dict
from usvswarm.errors import ScenarioError

DEFAULT_SWEEP_OUT = "usvswarm-sweep"
#: ``runs.parquet`` is rewritten after this many finished runs (and at the end).
PARQUET_EVERY = 10
#: Columns every row has, before the axis columns and the metrics.
BASE_COLUMNS = ("run_id", "seed_index", "seed")
STATUS_COLUMNS = ("status", "error", "wall_time_s", "success")
VEHICLE_MODELS = ("otter", "kinematic")
LOCK_NAME = ".usvswarm-sweep.lock"


# --------------------------------------------------------------------------------------
# sweep file
def _check_list(name: str, values, check: Callable[[object], bool] | None = None, rule: str = ""):
    if values is None:
        return
    if len(values) == 0:
        raise ValueError(f"{name}: empty list (omit the axis instead)")
    if check is not None:
        for v in values:
            if not check(v):
                raise ValueError(f"{name} must be {rule}, got {v!r}")


@dataclass(frozen=True)
class SweepAxes:
    """The swept values; every axis optional (absent = the base scenario's value).

    ``offset_m``: formation centre (along, across) the path start, metres.
    ``current_direction_deg``: where the current flows *to*, degrees clockwise from north:
    east = speed sin(dir), north = speed cos(dir). ``loss_time_s``: vehicle 0 stops responding
    at that time; a negative value means no loss (absent: the base scenario's losses).
    """

    n_vehicles: tuple[int, ...] | None = None
    spacing_m: tuple[float, ...] | None = None
    offset_m: tuple[tuple[float, float], ...] | None = None
    current_speed_mps: tuple[float, ...] | None = None
    current_direction_deg: tuple[float, ...] | None = None
    visibility_m: tuple[float, ...] | None = None
    alpha: tuple[float, ...] | None = None
    beta: tuple[float, ...] | None = None
    eta_m: tuple[float, ...] | None = None
    k_sat: tuple[float, ...] | None = None
    gps_noise_m: tuple[float, ...] | None = None
    gps_noise_tau_s: tuple[float, ...] | None = None
    loss_time_s: tuple[float, ...] | None = None
    vehicle_model: tuple[str, ...] | None = None

    def __post_init__(self):
        pos = (lambda v: v > 0, "> 0")
        nonneg = (lambda v: v >= 0, ">= 0")
        _check_list("n_vehicles", self.n_vehicles, lambda v: v >= 1, ">= 1")
        _check_list("spacing_m", self.spacing_m, *pos)
        _check_list("offset_m", self.offset_m)
        _check_list("current_speed_mps", self.current_speed_mps, *nonneg)
        _check_list("current_direction_deg", self.current_direction_deg)
        _check_list("visibility_m", self.visibility_m, *pos)
        _check_list("alpha", self.alpha, *nonneg)
        _check_list("beta", self.beta, *nonneg)
        _check_list("eta_m", self.eta_m, *pos)
        _check_list("k_sat", self.k_sat, *pos)
        _check_list("gps_noise_m", self.gps_noise_m, *nonneg)
        _check_list("gps_noise_tau_s", self.gps_noise_tau_s, *nonneg)
        _check_list("loss_time_s", self.loss_time_s)
        _check_list("vehicle_model", self.vehicle_model,
                    lambda v: str(v).strip().lower() in VEHICLE_MODELS,
                    f"one of {list(VEHICLE_MODELS)}")

    def items(self) -> list[tuple[str, tuple]]:
        """The given axes as (name, values) in field order."""
        return [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None]


@dataclass(frozen=True)
class SweepRunSection:
    """Per-run options: ``t_max_s`` overrides ``sim.t_max_s``; ``figures`` writes run folders."""

    t_max_s: float | None = None
    figures: bool = False

    def __post_init__(self):
        if self.t_max_s is not None and not self.t_max_s > 0:
            raise ValueError(f"t_max_s must be > 0, got {self.t_max_s!r}")


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file (see the module docstring)."""

    name: str = "sweep"
    base: str = "portsmouth"
    seeds: int = 1
    root_seed: int = 0
    description: str = ""
    axes: SweepAxes = field(default_factory=SweepAxes)
    run: SweepRunSection = field(default_factory=SweepRunSection)
    base_dir: str = field(default=".", compare=False)
    source_text: str = field(default="", compare=False, repr=False)

    def __post_init__(self):
        if not self.name.strip():
            raise ValueError("name must not be empty")
        if self.seeds < 1:
            raise ValueError(f"seeds must be >= 1, got {self.seeds!r}")
        if self.root_seed < 0:
            raise ValueError(f"root_seed must be >= 0, got {self.root_seed!r}")

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for _, v in self.axes.items()) * self.seeds


def sweep_from_dict(data: dict, where: str = "sweep") -> SweepSpec:
    """Validate a TOML table into a :class:`SweepSpec` (errors name ``where: key.path``)."""
    data = dict(data)
    for internal in ("base_dir", "source_text"):
        if internal in data:
            raise ScenarioError(f"{where}: {internal}: unknown key")
    return from_dict(SweepSpec, data, where=f"{where}: ")


def parse_sweep(text: str, where: str = "sweep", base_dir: str = ".") -> SweepSpec:
    """A :class:`SweepSpec` from TOML text; ``base`` paths are relative to ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML ({exc})") from None
    spec = sweep_from_dict(data, where)
    return dataclasses.replace(spec, base_dir=str(base_dir), source_text=text)


def load_sweep(path: str | Path) -> SweepSpec:
    """A sweep from a TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read sweep file ({exc})") from None
    return parse_sweep(text, str(p), str(p.resolve().parent))


def example_sweep_text() -> str:
    from importlib import resources

    return resources.files("usvswarm.data").joinpath("sweeps/example.toml").read_text("utf-8")


def load_example_sweep() -> SweepSpec:
    """The built-in example sweep (``usvswarm sweep --example``)."""
    return parse_sweep(example_sweep_text(), "built-in example sweep")


def load_base_scenario(spec: SweepSpec):
    """The sweep's base scenario: a built-in name or a TOML path relative to the sweep file."""
    from usvswarm.scenario import BUILTIN_SCENARIOS, load_scenario

    b = spec.base
    if b in BUILTIN_SCENARIOS and not b.lower().endswith(".toml"):
        return load_scenario(b)
    p = Path(b)
    if not p.is_absolute():
        p = Path(spec.base_dir) / p
    if not p.exists():
        raise ScenarioError(
            f"sweep: base: {b!r} is neither a built-in scenario "
            f"({', '.join(BUILTIN_SCENARIOS)}) nor a file ({p})"
        )
    return load_scenario(p)


# --------------------------------------------------------------------------------------
# runs
def seed_for(root_seed: int, seed_index: int) -> int:
    """Seed of seed index ``k``: ``SeedSequence([root_seed, k]).generate_state(1)[0]``."""
    return int(np.random.SeedSequence([int(root_seed), int(seed_index)]).generate_state(1)[0])


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its id, axis values, seed and fully resolved scenario."""

    run_id: str
    index: int
    axes: tuple[tuple[str, object], ...]
    seed_index: int
    seed: int
    scenario: object  #: usvswarm.scenario.Scenario

    def axis_columns(self) -> dict:
        return axis_columns(dict(self.axes))


def axis_columns(axes: dict) -> dict:
    """Axis values as flat row columns (``offset_m`` -> ``offset_along_m``, ``offset_across_m``)."""
    cols: dict = {}
    for name, v in axes.items():
        if name == "offset_m":
            cols["offset_along_m"] = float(v[0])
            cols["offset_across_m"] = float(v[1])
        else:
            cols[name] = v
    return cols


def current_en(speed_mps: float, direction_deg: float) -> tuple[float, float]:
    """(east, north) m/s of a current flowing *to* ``direction_deg`` (clockwise from north)."""
    d = math.radians(direction_deg)
    e, n = speed_mps * math.sin(d), speed_mps * math.cos(d)
    # exact zeros for the cardinal directions (sin(pi) = 1.2e-16)
    return (0.0 if abs(e) < 1e-15 else e), (0.0 if abs(n) < 1e-15 else n)


def apply_axes(base, axes: dict, seed: int, run: SweepRunSection | None = None):
    """The base scenario with the axis values, the seed and the per-run options applied.

    Outputs (figures, report, export, animation) are switched off. Invalid combinations raise
    :class:`ScenarioError` naming the axis values.
    """
    from usvswarm.scenario import VehicleKind, VehicleLoss

    R = dataclasses.replace
    try:
        initial = R(base.initial, **{k: (tuple(map(float, v)) if k == "offset_m" else v)
                                     for k, v in axes.items()
                                     if k in ("n_vehicles", "spacing_m", "offset_m")})
        swarm = R(base.swarm, **{k: float(v) for k, v in axes.items()
                                 if k in ("visibility_m", "alpha", "beta", "eta_m", "k_sat")})
        current = base.current
        if "current_speed_mps" in axes or "current_direction_deg" in axes:
            speed = axes.get("current_speed_mps", current.speed_mps)
            if "current_direction_deg" in axes:
                direction = axes["current_direction_deg"]
            elif current.speed_mps > 0:
                direction = math.degrees(math.atan2(current.east_mps, current.north_mps))
            elif speed > 0:
                raise ScenarioError(
                    f"axes.current_speed_mps = {speed!r} needs axes.current_direction_deg "
                    "(the base scenario's current is zero, so it has no direction)"
                )
            else:
                direction = 0.0
            e, n = current_en(float(speed), float(direction))
            current = R(current, east_mps=e, north_mps=n)
        sim_kw: dict = {"seed": int(seed)}
        if "gps_noise_m" in axes:
            sim_kw["gps_noise_m"] = float(axes["gps_noise_m"])
        if "gps_noise_tau_s" in axes:
            sim_kw["gps_noise_tau_s"] = float(axes["gps_noise_tau_s"])
        if "loss_time_s" in axes:
            t = float(axes["loss_time_s"])
            sim_kw["losses"] = (VehicleLoss(0, t),) if t >= 0 else ()
        if run is not None and run.t_max_s is not None:
            sim_kw["t_max_s"] = float(run.t_max_s)
        sim = R(base.sim, **sim_kw)
        vehicle = base.vehicle
        if "vehicle_model" in axes:
            vehicle = R(vehicle, model=VehicleKind(str(axes["vehicle_model"]).strip().lower()))
        outputs = R(base.outputs, figures=bool(run.figures) if run else False,
                    report=bool(run.figures) if run else False, export=False, animate=False)
        return R(base, initial=initial, swarm=swarm, current=current, sim=sim, vehicle=vehicle,
                 outputs=outputs)
    except ScenarioError:
        raise
    except (TypeError, ValueError) as exc:
        shown = ", ".join(f"{k} = {v!r}" for k, v in axes.items())
        raise ScenarioError(f"sweep axes ({shown}): {exc}") from None


def plan_runs(spec: SweepSpec, base=None) -> list[SweepRun]:
    """Every run of the sweep in its deterministic order (axes product, then seeds)."""
    base = load_base_scenario(spec) if base is None else base
    names = [n for n, _ in spec.axes.items()]
    values = [v for _, v in spec.axes.items()]
    width = max(4, len(str(spec.n_runs - 1)))
    seeds = [seed_for(spec.root_seed, k) for k in range(spec.seeds)]
    runs = []
    for index, (point, k) in enumerate(itertools.product(itertools.product(*values),
                                                         range(spec.seeds))):
        axes = dict(zip(names, point))
        sc = apply_axes(base, axes, seeds[k], spec.run)
        runs.append(SweepRun(f"r{index:0{width}d}", index, tuple(axes.items()), k, seeds[k], sc))
    return runs


# --------------------------------------------------------------------------------------
# executing one run (in a worker)
def _planning_key(sc) -> tuple:
    """The scenario reduced to what the offline layer reads (map, endpoints, safety, current)."""
    uses_current = sc.planner.current_aware and sc.current.speed_mps > 0
    return (sc.map, sc.planner, sc.path,
            float(sc.guidance.speed_mps) if uses_current else None,
            tuple(map(float, sc.current.vector)) if uses_current else None,
            str(sc.base_dir))


@functools.lru_cache(maxsize=8)
def _cached_plan(map_section, planner, path_section, speed_mps, current_vec, base_dir):
    from usvswarm.pipeline import plan_scenario
    from usvswarm.scenario import CurrentSection, Scenario

    guidance = Scenario().guidance
    if speed_mps is not None:
        guidance = dataclasses.replace(guidance, speed_mps=speed_mps)
    current = CurrentSection(*current_vec) if current_vec is not None else CurrentSection()
    return plan_scenario(Scenario(map=map_section, planner=planner, path=path_section,
                                  guidance=guidance, current=current, base_dir=base_dir))


def cached_plan(sc):
    """The plan of ``sc``, cached per process (``functools.lru_cache`` on the planning inputs:
    map, start, goal, safety, path options, current): A* is identical across seeds."""
    return _cached_plan(*_planning_key(sc))


def run_pipeline(sc, run_dir: str | None = None) -> dict:
    """The default run function: plan (cached) + simulate + metrics, as ``run_scenario``.

    With ``run_dir`` the whole run folder is written by
    :func:`usvswarm.pipeline.run_scenario` (figures, report).
    """
    from usvswarm import pipeline

    plan = cached_plan(sc)
    if run_dir is not None:
        return pipeline.run_scenario(sc, run_dir, overwrite=True, write=True, plan=plan).metrics
    return pipeline.run_scenario(sc, ".", write=False, plan=plan).metrics


def _single_thread_numba() -> None:
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - a worker without threading layer still runs
        pass


def flatten_metrics(metrics: dict) -> dict:
    """Scalars of ``metrics.json`` as flat columns; ``per_vehicle`` summed (``total_*``).

    Nested tables become ``a.b`` keys; other lists are dropped. From ``per_vehicle`` the
    numeric fields are summed (``total_distance_m``, ``total_energy_proxy_m3ps2``) and booleans
    counted (``n_active_at_end``).
    """
    out: dict = {}

    def scalar(v):
        if isinstance(v, np.generic):
            v = v.item()
        return v if v is None or isinstance(v, (bool, int, float, str)) else _DROP

    def walk(d: dict, prefix: str):
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(v, key + ".")
            elif k == "per_vehicle" and isinstance(v, (list, tuple)):
                out.update(_aggregate_per_vehicle(v, prefix))
            else:
                s = scalar(v)
                if s is not _DROP:
                    out[key] = s

    walk(metrics, "")
    return out


_DROP = object()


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
    """Arrived, no collision, no grounding."""
    return (bool(metrics.get("arrived")) and not metrics.get("collisions")
            and not metrics.get("groundings"))


def make_row(run: SweepRun, metrics: dict | None, wall_time_s: float, error: str = "") -> dict:
    """The journal row of a finished run (``metrics=None``: the run failed with ``error``)."""
    row: dict = {"run_id": run.run_id, "seed_index": run.seed_index, "seed": run.seed}
    row.update(run.axis_columns())
    ok = metrics is not None
    row.update({"status": "ok" if ok else "error", "error": "" if ok else error,
                "wall_time_s": float(wall_time_s), "success": ok and is_success(metrics)})
    if ok:
        for k, v in flatten_metrics(metrics).items():
            if k not in ("seed",) and k not in BASE_COLUMNS:
                row[k] = v
    return row


def execute_run(run: SweepRun, run_fn: Callable | None = None, run_dir: str | None = None) -> dict:
    """Run one sweep run and return its row; an exception becomes an error row (in a worker)."""
    _single_thread_numba()
    fn = run_pipeline if run_fn is None else run_fn
    t0 = time.perf_counter()
    try:
        metrics = fn(run.scenario) if run_dir is None else fn(run.scenario, run_dir)
    except Exception as exc:  # noqa: BLE001 - recorded in the row, the sweep goes on
        return make_row(run, None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
    return make_row(run, dict(metrics), time.perf_counter() - t0)


# --------------------------------------------------------------------------------------
# journal: runs.csv (append + flush per row) and runs.parquet (atomic rewrite)
def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    return str(v)


class Journal:
    """``runs.csv``: one row per finished run, appended, flushed and fsynced as it arrives.

    A row with a column the header lacks makes the whole file be rewritten atomically with the
    extended header (rare: only the first ok run after error rows, or a new metric).
    """

    def __init__(self, path: Path, rows: list[dict] | None = None, columns: Iterable[str] = ()):
        self.path = Path(path)
        self.rows: list[dict] = list(rows or [])
        cols = list(dict.fromkeys(columns))
        for r in self.rows:
            cols += [c for c in r if c not in cols]
        self.columns = cols
        self._rewrite()

    @property
    def run_ids(self) -> set[str]:
        return {r["run_id"] for r in self.rows}

    def _rewrite(self) -> None:
        from usvswarm.fileio import write_text

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([r.get(c, "") for c in self.columns])
        write_text(self.path, buf.getvalue())

    def append(self, row: dict) -> None:
        row = {k: _cell(v) for k, v in row.items()}
        self.rows.append(row)
        new = [c for c in row if c not in self.columns]
        if new:
            self.columns += new
            self._rewrite()
            return
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([row.get(c, "") for c in self.columns])
        with open(self.path, "a", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())


def read_journal(path: Path) -> list[dict]:
    """Complete rows of a ``runs.csv`` (a half-written last line of a killed sweep is dropped;
    a run id seen twice keeps its first row)."""
    p = Path(path)
    if not p.exists():
        return []
    text = p.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    rows, seen = [], set()
    for r in csv.DictReader(io.StringIO(text)):
        rid = r.get("run_id")
        if not rid or rid in seen or None in r:
            continue
        seen.add(rid)
        rows.append({k: ("" if v is None else v) for k, v in r.items()})
    return rows


def load_runs(path: str | Path):
    """``runs.csv`` as a pandas DataFrame with numeric and boolean columns typed."""
    import pandas as pd

    p = Path(path)
    df = pd.read_csv(p, keep_default_na=True,
                     dtype={"run_id": str, "status": str, "error": str})
    for c in df.columns:
        if df[c].dtype == object:
            vals = set(df[c].dropna().unique())
            if vals and vals <= {"True", "False", True, False}:
                df[c] = df[c].map({"True": True, "False": False, True: True, False: False}
                                  ).astype("boolean")
    if "error" in df.columns:
        df["error"] = df["error"].fillna("")
    if "run_id" in df.columns:
        df = df.drop_duplicates("run_id", keep="first").reset_index(drop=True)
    return df


def write_parquet(csv_path: Path, parquet_path: Path) -> Path:
    """Rewrite ``runs.parquet`` from the journal atomically (temp file + os.replace)."""
    from usvswarm.fileio import atomic_write

    df = load_runs(csv_path)
    return atomic_write(parquet_path, lambda p: df.to_parquet(p, index=False))


# --------------------------------------------------------------------------------------
# results folder
def sweep_fingerprint(spec: SweepSpec, base, runs: list[SweepRun]) -> dict:
    """What makes two sweeps the same: the parsed file, the resolved base scenario, the runs."""
    from usvswarm.scenario import scenario_to_dict

    sweep = to_dict(spec)
    for k in ("base_dir", "source_text"):
        sweep.pop(k, None)
    content = {
        "sweep": sweep,
        "base_scenario": scenario_to_dict(base),
        "runs": [{"run_id": r.run_id, **axis_columns(dict(r.axes)), "seed_index": r.seed_index,
                  "seed": r.seed} for r in runs],
    }
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()
    return {"fingerprint": digest, **content}


def prepare_sweep_dir(out: Path, info: dict, spec: SweepSpec, resume: bool) -> list[dict]:
    """Check the results folder (created and locked by :func:`_folder_lock`); return the
    journal rows already there (resume)."""
    from usvswarm.fileio import write_json, write_text

    existing: list[dict] = []
    if any(p.name != LOCK_NAME for p in out.iterdir()):
        old = out / "sweep.json"
        try:
            same = json.loads(old.read_text("utf-8")).get("fingerprint") == info["fingerprint"]
        except (OSError, ValueError):
            same = False
        if not same:
            raise ScenarioError(
                f"--out {out}: folder is not empty and holds no results of this sweep "
                "(choose another --out)"
            )
        if not resume:
            raise ScenarioError(
                f"--out {out}: already holds results of this sweep (use --resume to run only "
                "the missing runs, or another --out)"
            )
        existing = read_journal(out / "runs.csv")
    write_text(out / "sweep.toml", spec.source_text or _dump_spec(spec))
    write_json(out / "sweep.json", info)
    return existing


def _dump_spec(spec: SweepSpec) -> str:
    import tomli_w

    d = to_dict(spec)
    d.pop("base_dir", None)
    d.pop("source_text", None)
    return tomli_w.dumps(d)


# --------------------------------------------------------------------------------------
# engine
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
) -> SweepResult:
    """Run (or resume) a sweep on Dask and write the results folder.

    ``client``: an existing ``distributed.Client``; else ``scheduler`` (an address, used with
    ``Client(address)``); else a loopback :func:`local_cluster` of ``workers`` processes.
    ``run_fn(scenario) -> metrics dict`` (``run_fn(scenario, run_dir)`` with ``[run] figures``)
    replaces the pipeline, e.g. in tests; it must be picklable to the workers.
    """
    t_start = time.perf_counter()
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers {workers}: must be >= 1")
    base = load_base_scenario(spec)
    runs = plan_runs(spec, base)
    out = Path(out_dir)
    info = sweep_fingerprint(spec, base, runs)
    with _folder_lock(out):
        return _run_locked(spec, out, runs, info, t_start, workers=workers, scheduler=scheduler,
                           client=client, resume=resume, progress=progress, run_fn=run_fn,
                           summary=summary, parquet_every=parquet_every)


@contextlib.contextmanager
def _folder_lock(out: Path):
    """An exclusive ``flock`` on ``DIR/.usvswarm-sweep.lock``: one sweep per folder at a time."""
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: exists and is not a folder")
    existed = out.exists()
    out.mkdir(parents=True, exist_ok=True)
    lock_path = out / LOCK_NAME
    fh = open(lock_path, "a+")  # noqa: SIM115 - closed below
    try:
        try:
            import fcntl

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - not POSIX: no lock
            pass
        except OSError:
            raise ScenarioError(f"--out {out}: another sweep is writing to this folder") from None
        yield
    except BaseException:
        if not existed and set(p.name for p in out.iterdir()) <= {LOCK_NAME}:
            lock_path.unlink(missing_ok=True)
            out.rmdir()
        raise
    finally:
        fh.close()


def write_run_scenarios(out: Path, runs: list[SweepRun]) -> None:
    """``DIR/scenarios/<run_id>.toml``: each run's resolved scenario, so that
    ``usvswarm run DIR/scenarios/<run_id>.toml`` reproduces the run's row exactly."""
    from usvswarm.fileio import write_text
    from usvswarm.scenario import dump_scenario

    folder = out / "scenarios"
    for r in runs:
        target = folder / f"{r.run_id}.toml"
        if not target.exists():
            write_text(target, dump_scenario(r.scenario))


def _run_locked(spec, out, runs, info, t_start, *, workers, scheduler, client, resume, progress,
                run_fn, summary, parquet_every) -> SweepResult:
    existing = prepare_sweep_dir(out, info, spec, resume)
    write_run_scenarios(out, runs)
    known = {r.run_id for r in runs}
    existing = [r for r in existing if r["run_id"] in known]
    columns = list(BASE_COLUMNS) + list(axis_columns(dict(runs[0].axes))) + list(STATUS_COLUMNS)
    journal = Journal(out / "runs.csv", existing, columns)
    todo = [r for r in runs if r.run_id not in journal.run_ids]
    counts = {"ok": sum(r.get("status") == "ok" for r in existing),
              "error": sum(r.get("status") != "ok" for r in existing)}

    if todo:
        _submit_and_collect(todo, journal, counts, out, spec, workers=workers,
                            scheduler=scheduler, client=client, progress=progress,
                            run_fn=run_fn, parquet_every=parquet_every)
    write_parquet(journal.path, out / "runs.parquet")
    summary_path = None
    if summary:
        from usvswarm.viz.sweep_figures import write_sweep_summary

        df = load_runs(journal.path)
        summary_path = write_sweep_summary(out, df, [n for n, _ in spec.axes.items()],
                                           spec.source_text or _dump_spec(spec),
                                           title=f"usvswarm sweep: {spec.name}")
    n_success = sum(r.get("success") == "True" for r in journal.rows)
    return SweepResult(out, len(runs), len(todo), counts["ok"], counts["error"], n_success,
                       summary_path, time.perf_counter() - t_start)


def _submit_and_collect(todo, journal, counts, out, spec, *, workers, scheduler, client,
                        progress, run_fn, parquet_every) -> None:
    from distributed import Client, as_completed

    own_cluster = own_client = None
    if client is None:
        if scheduler:
            try:
                client = own_client = Client(scheduler)
            except OSError as exc:
                raise ScenarioError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        else:
            own_cluster = local_cluster(workers)
            client = own_client = Client(own_cluster)
    bar = _progress_bar(len(journal.rows) + len(todo), len(journal.rows), progress, spec.name)
    token = uuid.uuid4().hex[:8]
    try:
        futures = {}
        for run in todo:
            run_dir = str((out / "runs" / run.run_id).resolve()) if spec.run.figures else None
            fut = client.submit(execute_run, run, run_fn, run_dir, pure=False,
                                key=f"usvswarm-sweep-{run.run_id}-{token}")
            futures[fut.key] = (fut, run)
        since_parquet = 0
        for fut in as_completed([f for f, _ in futures.values()]):
            run = futures.pop(fut.key)[1]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after retries
                row = make_row(run, None, float("nan"), f"{type(exc).__name__}: {exc}")
            fut.release()
            journal.append(row)
            counts["ok" if row["status"] == "ok" else "error"] += 1
            since_parquet += 1
            if since_parquet >= parquet_every:
                write_parquet(journal.path, out / "runs.parquet")
                since_parquet = 0
            if bar is not None:
                bar.set_postfix(done=counts["ok"], failed=counts["error"], refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


# --------------------------------------------------------------------------------------
# statistics used by the summary
def wilson_interval(k, n, z: float = 1.959963984540054):
    """Wilson score interval of a binomial proportion k/n (95 % by default); nan for n = 0."""
    k = np.asarray(k, float)
    n = np.asarray(n, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1.0 + z * z / n
        centre = (p + z * z / (2 * n)) / denom
        half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return centre - half, centre + half


def mean_ci(values, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval of the finite ``values`` (nan if fewer than 2)."""
    from scipy import stats

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    if v.size < 2:
        return m, math.nan, math.nan
    h = float(stats.t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - h, m + h


# --------------------------------------------------------------------------------------
# CLI
def run_sweep_cli(args) -> int:
    """``usvswarm sweep``: parse the arguments, run the sweep, print one summary line."""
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
                    resume=bool(args.resume), progress=progress)
    total = res.n_ok + res.n_error
    rate = f"{res.n_success / total:.0%}" if total else "n/a"
    print(f"sweep {spec.name}: {res.n_runs} runs ({res.n_submitted} run now, {res.n_ok} ok, "
          f"{res.n_error} errors), success {rate}, {res.wall_time_s:.1f} s wall "
          f"-> {res.out_dir}/summary.html")
    return 0


__all__ = [
    "SweepAxes",
    "SweepResult",
    "SweepRun",
    "SweepRunSection",
    "SweepSpec",
    "apply_axes",
    "current_en",
    "execute_run",
    "flatten_metrics",
    "load_base_scenario",
    "load_example_sweep",
    "load_runs",
    "load_sweep",
    "mean_ci",
    "parse_sweep",
    "plan_runs",
    "run_pipeline",
    "run_sweep",
    "run_sweep_cli",
    "seed_for",
    "wilson_interval",
]
