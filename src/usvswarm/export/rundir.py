"""Reading a run folder for export: ``plan.json``, ``trajectories.csv``, ``path.csv``,
optional ``scenario.toml`` and ``ships.csv``; settings resolved from them once. The file
readers here (``read_table``, ``numeric_column``, ``read_json``, ``read_toml``) are the one
reader of a run folders files; the replay (:mod:`usvswarm.viz.replay_run`) uses them too.

Every file is read once per :func:`usvswarm.export.export_run` and the derived arrays
(tracks per vehicle and ship, the (T, N) position block, path arrays, routes) are computed
once and shared by every writer (:class:`Run` caches them).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError
from usvswarm.export.options import DEFAULT_START_TIME, ExportOptions, parse_time
from usvswarm.maps.grid import GeoReference

TRAJ_REQUIRED = ("t", "vehicle", "x_m", "y_m")
PATH_REQUIRED = ("s_m", "x_m", "y_m", "psi_rad")
SHIPS_REQUIRED = ("t", "ship", "x_m", "y_m")  # ships.csv also has course_rad, speed_mps
SHIPS_FILE = "ships.csv"


@dataclass(frozen=True)
class Track:
    """One moving object's finite samples, time ordered: t (K,) s and xy (K, 2) map m.

    ``kind`` is ``"vehicle"`` (``ident`` the integer id) or ``"ship"`` (``ident`` its name).
    """

    kind: str
    ident: int | str
    t: np.ndarray
    xy: np.ndarray

    @property
    def name(self) -> str:
        return f"vehicle {self.ident}" if self.kind == "vehicle" else str(self.ident)


def fail(path: Path, what: str):
    raise ExportError(f"{path}: {what}")


def read_table(path: Path, required: tuple[str, ...], optional: tuple[str, ...] | None = None):
    """pandas frame of the CSV ``path`` with the ``required`` columns (and, when ``optional``
    is given, only those and these); ExportError naming the file if it cannot be read, lacks
    a required column or has no rows."""
    import pandas as pd

    try:
        if optional is None:
            df = pd.read_csv(path)
        else:
            wanted = set(required) | set(optional)
            df = pd.read_csv(path, usecols=lambda c: c in wanted)
    except Exception as exc:  # pandas raises several types
        fail(path, f"cannot be read as CSV ({type(exc).__name__}: {exc})".replace("\n", " "))
    missing = [c for c in required if c not in df.columns]
    if missing:
        fail(path, f"missing column(s) {', '.join(missing)}")
    if len(df) == 0:
        fail(path, "no rows")
    short = _short_last_row(path)
    if short is not None:
        fail(path, f"the last row has {short[0]} of the header's {short[1]} fields (a truncated "
                   "file?)")
    return df


def _short_last_row(path: Path, tail_bytes: int = 65536):
    """(fields, header fields) if the CSV's last row has fewer fields than its header (a
    file cut short: pandas would pad the row with NaN), else None; quoted text is not
    counted (a comma in quotes is no separator), so such files are not checked."""
    try:
        with open(path, "rb") as f:
            header = f.readline()
            f.seek(0, 2)
            size = f.tell()
            f.seek(max(0, size - tail_bytes))
            tail = f.read()
    except OSError:
        return None
    rows = [ln for ln in tail.splitlines() if ln.strip()]
    if size <= len(header) or not rows or b'"' in header or b'"' in rows[-1]:
        return None
    n_head = header.count(b",") + 1
    n_last = rows[-1].count(b",") + 1
    return (n_last, n_head) if n_last < n_head else None


def numeric_column(df, col: str, path: Path, finite: bool = False) -> np.ndarray:
    """Column ``col`` as floats (NaN where not a number; ExportError there if ``finite``)."""
    import pandas as pd

    v = pd.to_numeric(df[col], errors="coerce").to_numpy(float)
    if finite and not np.isfinite(v).all():
        fail(path, f"column {col} has a non-numeric value {df[col][~np.isfinite(v)].iloc[0]!r}")
    return v


def read_csv(path: Path, required: tuple[str, ...], numeric=None):
    """pandas frame of a CSV with the ``required`` columns, those in ``numeric`` as floats."""
    numeric = required if numeric is None else numeric
    if not path.is_file():
        fail(path, "file not found")
    df = read_table(path, required)
    for c in numeric:
        df[c] = numeric_column(df, c, path, finite=c in ("t", "vehicle", "s_m"))
    return df


def read_json(path: Path, *, required: bool = True) -> dict:
    """The JSON object in ``path`` ({} when absent and not ``required``), else ExportError."""
    if not path.is_file():
        if required:
            fail(path, "file not found")
        return {}
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        fail(path, f"invalid JSON ({exc})")
    if not isinstance(d, dict):
        fail(path, "top level must be a JSON object")
    return d


def read_toml(path: Path) -> dict:
    """The TOML document in ``path`` as a dict ({} when absent), else ExportError."""
    if not path.is_file():
        return {}
    import tomllib

    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        fail(path, f"invalid TOML ({exc})")


def read_georef(plan: dict, plan_path: Path) -> GeoReference | None:
    m = plan.get("map")
    if not isinstance(m, dict):
        fail(plan_path, "missing key 'map' (an object)")
    if "georef" not in m:
        fail(plan_path, "missing key 'map.georef'")
    g = m["georef"]
    if g is None:
        return None
    if not isinstance(g, dict):
        fail(plan_path, f"key 'map.georef' must be an object or null, got {g!r}")
    vals = {}
    for key in ("lat0_deg", "lon0_deg", "x0_m", "y0_m"):
        if key not in g:
            fail(plan_path, f"missing key 'map.georef.{key}'")
        v = g[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            fail(plan_path, f"key 'map.georef.{key}' must be a finite number, got {v!r}")
        vals[key] = float(v)
    if not -90.0 <= vals["lat0_deg"] <= 90.0:
        fail(plan_path, f"key 'map.georef.lat0_deg' out of [-90, 90]: {vals['lat0_deg']!r}")
    if not -180.0 <= vals["lon0_deg"] <= 180.0:
        fail(plan_path, f"key 'map.georef.lon0_deg' out of [-180, 180]: {vals['lon0_deg']!r}")
    return GeoReference(**vals)


@dataclass(eq=False)
class Run:
    """A validated run folder and the arrays derived from it (each computed once)."""

    run_dir: Path
    plan: dict
    georef: GeoReference | None
    traj: object  # pandas.DataFrame, sorted by (vehicle, t)
    path: object  # pandas.DataFrame
    scenario: dict
    ships: object = None  # pandas.DataFrame of ships.csv, or None
    _cache: dict = field(default_factory=dict, repr=False)

    @cached_property
    def vehicle_tracks(self) -> dict[int, Track]:
        """vehicle id -> its track (finite samples, time ordered)."""
        df = self.traj
        vid = df["vehicle"].to_numpy()
        t = df["t"].to_numpy(float)
        xy = df[["x_m", "y_m"]].to_numpy(float)
        ok = np.isfinite(xy).all(axis=1)
        ids, starts = np.unique(vid, return_index=True)  # traj is sorted by (vehicle, t)
        out = {}
        for k, (v, a) in enumerate(zip(ids.tolist(), starts.tolist())):
            b = starts[k + 1] if k + 1 < ids.size else vid.size
            sel = ok[a:b]
            if not sel.any():
                fail(self.run_dir / "trajectories.csv", f"vehicle {int(v)} has no finite x_m/y_m")
            out[int(v)] = Track("vehicle", int(v), t[a:b][sel], xy[a:b][sel])
        return out

    @cached_property
    def ship_tracks(self) -> list[Track]:
        """One track per ship of ``ships.csv`` (in order of first appearance); [] without it."""
        df = self.ships
        if df is None:
            return []
        names = df["ship"].to_numpy()
        t = df["t"].to_numpy(float)
        xy = df[["x_m", "y_m"]].to_numpy(float)
        ok = np.isfinite(xy).all(axis=1)
        _, first, inverse = np.unique(names.astype(str), return_index=True, return_inverse=True)
        out = []
        for k in np.argsort(first, kind="stable").tolist():
            rows = np.flatnonzero((inverse.ravel() == k) & ok)
            if rows.size == 0:
                continue  # a ship never on the map (all positions missing) has no track
            rows = rows[np.argsort(t[rows], kind="stable")]
            out.append(Track("ship", ship_name(names[first[k]]), t[rows], xy[rows]))
        return out

    @cached_property
    def position_block(self):
        """(ids (N,), positions (T, N, 2), active (T, N)) on the union of sample times."""
        df = self.traj
        ids = np.unique(df["vehicle"].to_numpy())
        times = np.unique(df["t"].to_numpy(float))
        ti = np.searchsorted(times, df["t"].to_numpy(float))
        vi = np.searchsorted(ids, df["vehicle"].to_numpy())
        pos = np.full((times.size, ids.size, 2), np.nan)
        pos[ti, vi, 0] = df["x_m"].to_numpy(float)
        pos[ti, vi, 1] = df["y_m"].to_numpy(float)
        act = np.zeros((times.size, ids.size), bool)
        if "active" in df.columns:
            a = df["active"]
            if a.dtype == object:
                a = a.astype(str).str.strip().str.lower().isin(("true", "1", "1.0"))
            act[ti, vi] = np.asarray(a, bool)
        else:
            act[ti, vi] = True
        act &= np.isfinite(pos).all(axis=-1)
        return ids, pos, act

    @cached_property
    def path_arrays(self):
        """(s (S,) m, xy (S, 2) m, psi (S,) rad) of path.csv."""
        p = self.path
        return (p["s_m"].to_numpy(float), p[["x_m", "y_m"]].to_numpy(float),
                p["psi_rad"].to_numpy(float))

    @property
    def waypoints(self) -> np.ndarray | None:
        """Planner waypoints (M, 2) map m, or None when plan.json has none."""
        wps = self.plan.get("waypoints_m") or []
        return np.asarray(wps, float).reshape(-1, 2) if len(wps) else None

    def memo(self, key, compute):
        """``compute()`` once per ``key`` for this run (e.g. routes shared by QGC and MOOS)."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]


def ship_name(value) -> str:
    """A ship's label: its ``ship`` value; an integer id ``3`` reads ``ship 3``."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return f"ship {int(value)}"
    if isinstance(value, (float, np.floating)) and float(value).is_integer():
        return f"ship {int(value)}"
    return str(value).strip()


def load_run(run_dir) -> Run:
    """Read and validate a run folder (ExportError naming the file and key)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExportError(f"{run_dir}: run folder not found")
    plan_path = run_dir / "plan.json"
    plan = read_json(plan_path)
    georef = read_georef(plan, plan_path)
    wps = plan.get("waypoints_m")
    if wps is not None:
        try:
            arr = np.asarray(wps, float)
        except (TypeError, ValueError):
            fail(plan_path, f"key 'waypoints_m' must be a list of [x, y], got {wps!r}"[:200])
        if arr.size and (arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all()):
            fail(plan_path, "key 'waypoints_m' must be a list of finite [x, y] pairs")
    traj = read_csv(run_dir / "trajectories.csv", TRAJ_REQUIRED)
    vid = traj["vehicle"].to_numpy(float)
    if np.any(vid != np.round(vid)) or np.any(vid < 0):
        bad = vid[(vid != np.round(vid)) | (vid < 0)][0]
        fail(run_dir / "trajectories.csv", f"column vehicle must hold ids >= 0, got {bad!r}")
    traj["vehicle"] = vid.astype(np.int64)
    traj = traj.sort_values(["vehicle", "t"], kind="stable").reset_index(drop=True)
    path = read_csv(run_dir / "path.csv", PATH_REQUIRED)
    pxy = path[["x_m", "y_m"]].to_numpy(float)
    if not np.isfinite(pxy).all():
        fail(run_dir / "path.csv", "non-finite x_m/y_m")
    ships = None
    ships_path = run_dir / SHIPS_FILE
    if ships_path.is_file():
        ships = read_csv(ships_path, SHIPS_REQUIRED, numeric=("t", "x_m", "y_m"))
        t = ships["t"].to_numpy(float)
        if not np.isfinite(t).all():
            fail(ships_path, "column t has a non-numeric value")
        if ships["ship"].isna().any():
            fail(ships_path, "column ship has an empty name")
    scen = read_toml(run_dir / "scenario.toml")
    return Run(run_dir, plan, georef, traj, path, scen, ships)


# -- settings ------------------------------------------------------------------------------
def _find(d: dict, keys: tuple[str, ...], tables: tuple[str, ...] = ()):
    """First value of one of ``keys`` in ``d[table]`` (tables in order), ``d``, then anywhere."""
    if not isinstance(d, dict):
        return None
    for tab in tables:
        sub = d.get(tab)
        if isinstance(sub, dict):
            for k in keys:
                if k in sub:
                    return sub[k]
    for k in keys:
        if k in d:
            return d[k]
    for v in d.values():
        if isinstance(v, dict):
            found = _find(v, keys, tables)
            if found is not None:
                return found
    return None


def _positive(value, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ExportError(f"{where} must be a positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Settings:
    """Resolved export settings: t = 0 epoch, acceptance radius (m), MOOS speed (m/s)."""

    start: _dt.datetime
    accept_m: float
    speed_mps: float


def settings(run: Run, opt: ExportOptions) -> Settings:
    scen_file = run.run_dir / "scenario.toml"
    if opt.start_time is not None:
        start = parse_time(opt.start_time, "ExportOptions.start_time")
    else:
        raw = _find(run.scenario, ("start_time_utc", "start_time"))
        where = f"{scen_file}: key start_time_utc"
        if raw is None:
            raw = run.plan.get("start_time_utc")
            where = f"{run.run_dir / 'plan.json'}: key 'start_time_utc'"
        start = DEFAULT_START_TIME if raw is None else parse_time(raw, where)
    accept = opt.acceptance_radius_m
    if accept is None:
        eta = _positive(_find(run.scenario, ("eta_m",), ("swarm",)), f"{scen_file}: key eta_m")
        accept = 2.0 * eta if eta is not None else 5.0
    speed = opt.speed_mps
    if speed is None:
        speed = _positive(
            _find(run.scenario, ("speed_mps", "formation_speed_mps", "u_star_mps"),
                  ("guidance", "virtual_target", "vt")),
            f"{scen_file}: key speed_mps",
        )
        speed = 1.0 if speed is None else speed
    return Settings(start, float(accept), float(speed))
