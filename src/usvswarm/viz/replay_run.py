"""Reading a run folder for the replay: ``trajectories.csv`` and the rest, as arrays.

The files are those of docs/INTERFACES.md "run folder" plus, from the traffic layer,
``ships.csv`` (``t, ship, x_m, y_m, course_rad, speed_mps``; ``course_rad`` from east,
counter-clockwise, as every angle in usvswarm) with ship sizes from ``[[traffic.ships]]`` of
``scenario.toml``. Only ``trajectories.csv`` is required; a folder without it is not a run
folder (:class:`~usvswarm.errors.ExportError`, naming the folder or the file at fault).
The files are read by the run-folder readers of :mod:`usvswarm.export.rundir`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError, MapError
from usvswarm.export.rundir import fail as _fail
from usvswarm.export.rundir import numeric_column as _numeric
from usvswarm.export.rundir import read_json, read_table, read_toml
from usvswarm.maps.raster import read_npy


@dataclass
class RunRecord:
    """What a run folder holds, as arrays: T recorded instants, N vehicles (map metres)."""

    run_dir: Path
    t: np.ndarray  # (T,) s
    ids: np.ndarray  # (N,) vehicle ids
    positions: np.ndarray  # (T, N, 2) m, NaN where not recorded
    headings: np.ndarray  # (T, N) rad, east = 0, counter-clockwise
    speeds: np.ndarray  # (T, N) m/s
    active: np.ndarray  # (T, N) bool
    path_xy: np.ndarray | None  # (P, 2) m
    path_s: np.ndarray | None  # (P,) m
    plan: dict
    scenario: dict
    metrics: dict
    land: np.ndarray | None  # (H, W) bool, row 0 north
    resolution_m: float | None
    ships: list  # [{"name", "length_m", "beam_m", "t", "xy", "course"}]


def _bool_column(df, col: str) -> np.ndarray:
    v = df[col]
    if v.dtype == bool:
        return v.to_numpy(bool)
    s = v.astype(str).str.strip().str.lower()
    return s.isin(("true", "1", "1.0", "yes")).to_numpy(bool)


def load_run(run_dir) -> RunRecord:
    """Read a run folder for the replay; ExportError naming the file if it is not one."""
    run_dir = Path(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise ExportError(f"{run_dir}: not a folder (give a run folder written by usvswarm run)")
    if not run_dir.is_dir():
        raise ExportError(f"{run_dir}: run folder not found")
    traj_path = run_dir / "trajectories.csv"
    if not traj_path.is_file():
        raise ExportError(f"{run_dir}: not a usvswarm run folder (no trajectories.csv)")
    df = read_table(traj_path, ("t", "vehicle", "x_m", "y_m"),
                     ("heading_rad", "speed_mps", "active"))
    t_all = _numeric(df, "t", traj_path, finite=True)
    vid = _numeric(df, "vehicle", traj_path, finite=True)
    if np.any(vid != np.round(vid)) or np.any(vid < 0):
        _fail(traj_path, "column vehicle must hold integer ids >= 0")
    t, ti = np.unique(t_all, return_inverse=True)
    ids, vi = np.unique(vid.astype(np.int64), return_inverse=True)
    T, N = len(t), len(ids)

    def grid_of(values, fill):
        a = np.full((T, N), fill, dtype=np.asarray(values).dtype)
        a[ti, vi] = values
        return a

    pos = np.stack([grid_of(_numeric(df, "x_m", traj_path), np.nan),
                    grid_of(_numeric(df, "y_m", traj_path), np.nan)], axis=-1)
    head = grid_of(_numeric(df, "heading_rad", traj_path), np.nan) if "heading_rad" in df \
        else np.full((T, N), np.nan)
    speed = grid_of(_numeric(df, "speed_mps", traj_path), np.nan) if "speed_mps" in df \
        else np.full((T, N), np.nan)
    act = grid_of(_bool_column(df, "active"), False) if "active" in df \
        else np.isfinite(pos).all(axis=2)

    path_xy = path_s = None
    path_csv = run_dir / "path.csv"
    if path_csv.is_file():
        pdf = read_table(path_csv, ("s_m", "x_m", "y_m"), ())
        path_s = _numeric(pdf, "s_m", path_csv, finite=True)
        path_xy = np.column_stack([_numeric(pdf, "x_m", path_csv, finite=True),
                                   _numeric(pdf, "y_m", path_csv, finite=True)])
    plan = read_json(run_dir / "plan.json", required=False)
    metrics = read_json(run_dir / "metrics.json", required=False)
    scenario = read_toml(run_dir / "scenario.toml")
    land, res = _read_map(run_dir, plan, scenario)
    ships = _read_ships(run_dir / "ships.csv", scenario)
    return RunRecord(run_dir, t, ids, pos, head, speed, act, path_xy, path_s, plan, scenario,
                     metrics, land, res, ships)


def _read_map(run_dir: Path, plan: dict, scenario: dict):
    npy = run_dir / "map.npy"
    if not npy.is_file():
        return None, None
    try:  # the map reader's checks: readable, 2-D, within the cell limit, 0/1 values
        land = read_npy(npy)
    except MapError as exc:
        raise ExportError(str(exc)) from None
    m = plan.get("map") if isinstance(plan.get("map"), dict) else {}
    res = m.get("resolution_m", plan.get("resolution_m"))
    if res is None:
        res = (scenario.get("map") or {}).get("resolution_m")
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not (math.isfinite(res)
                                                                          and res > 0):
        _fail(run_dir / "plan.json", f"key 'map.resolution_m' must be a positive number "
              f"(needed to place map.npy), got {res!r}")
    return land.astype(bool), float(res)


def _read_ships(path: Path, scenario: dict) -> list:
    """ships.csv (t, ship, x_m, y_m, course_rad, speed_mps) + sizes from [[traffic.ships]]."""
    if not path.is_file():
        return []
    df = read_table(path, ("t", "ship", "x_m", "y_m"), ("course_rad", "speed_mps"))
    sizes = {}
    traffic = scenario.get("traffic") if isinstance(scenario.get("traffic"), dict) else {}
    for k, s in enumerate(traffic.get("ships") or []):
        if isinstance(s, dict):
            sizes[str(s.get("name", k))] = s
    t = _numeric(df, "t", path, finite=True)
    x = _numeric(df, "x_m", path)
    y = _numeric(df, "y_m", path)
    course = _numeric(df, "course_rad", path) if "course_rad" in df else np.full(len(df), np.nan)
    speed = _numeric(df, "speed_mps", path) if "speed_mps" in df else np.full(len(df), np.nan)
    names = df["ship"].astype(str).to_numpy()
    out = []
    for name in dict.fromkeys(names):  # one entry per ship, in order of appearance
        sel = names == name
        order = np.argsort(t[sel], kind="stable")
        size = sizes.get(name, {})
        length = _size(size.get("length_m"), path, name, "length_m")
        beam = _size(size.get("beam_m"), path, name, "beam_m")
        out.append({"name": name, "length_m": length, "beam_m": beam, "t": t[sel][order],
                    "xy": np.column_stack([x[sel], y[sel]])[order],
                    "course": course[sel][order], "speed": speed[sel][order]})
    return out


def _size(v, path: Path, name: str, key: str):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        _fail(path.parent / "scenario.toml", f"traffic.ships {name!r}: {key} must be a positive "
              f"number, got {v!r}")
    return float(v)
