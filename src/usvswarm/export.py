"""Exports of a run folder to GIS, GPS, autopilot and MOOS-IvP formats (issue #5).

``export_run(run_dir)`` reads ``plan.json``, ``trajectories.csv`` and ``path.csv`` (and,
optionally, ``scenario.toml``) of a run folder (see ``docs/INTERFACES.md``) and writes into
``run_dir/export/``:

=====================  ==============================================================
format                 files
=====================  ==============================================================
``GEOJSON``            ``tracks.geojson``: RFC 7946 FeatureCollection, WGS84 ``[lon, lat]``
``GPX``                ``tracks.gpx``: GPX 1.1, one ``<trk>`` per vehicle, path as ``<rte>``
``KML``                ``tracks.kml``: KML 2.2 (Google Earth), styled LineStrings
``QGC_WPL``            ``missions/vehicle_<i>.waypoints``: QGC WPL 110 (ArduPilot Rover)
``MOOS``               ``moos/usv_<i>.bhv`` (``BHV_Waypoint``) and ``moos/origin.moos``
``PARQUET``            ``trajectories.parquet``: trajectories.csv columns + lat/lon
``CSV``                ``trajectories_wgs84.csv``, ``path_wgs84.csv``: the CSVs + lat/lon
=====================  ==============================================================

Geographic conversions use the map's :class:`~usvswarm.maps.grid.GeoReference` rebuilt from
``plan.json["map"]["georef"]`` (local transverse Mercator, map metres <-> WGS84).

Decisions (documented once here):

* **Times** (GPX, GeoJSON/KML properties) are ``start_time + t``. ``start_time`` is
  :attr:`ExportOptions.start_time`, else a ``start_time_utc`` (or ``start_time``) value in
  ``scenario.toml`` or ``plan.json``, else ``2020-01-01T00:00:00Z``. Written as ISO-8601 UTC
  with millisecond resolution and a ``Z`` suffix.
* **Per-vehicle routes** (QGC WPL, MOOS): the planner's waypoints (``plan.json``
  ``waypoints_m``; or the smooth path resampled every ``route_spacing_m``) shifted by the
  vehicle's mean formation offset from the barycentre, expressed in the path's
  Serret-Frenet frame (along, cross; left positive) and averaged over the last
  ``offset_tail_fraction`` of the run (after aggregation). Each waypoint k of vehicle i is
  ``w_k + R(psi_f(w_k)) [along_i, cross_i]``. ``offset_routes=False`` gives every vehicle the
  plain waypoints.
* **Acceptance / capture radius**: :attr:`ExportOptions.acceptance_radius_m`, else
  ``2 * eta_m`` (the swarm's minimum separation, from ``scenario.toml``), else 5 m.
* **MOOS speed**: :attr:`ExportOptions.speed_mps`, else the scenario's formation speed u*
  (``speed_mps`` in a ``guidance``/``virtual_target`` table), else 1.0 m/s.
* **MOOS local frame**: MOOS-IvP's ``CMOOSGeodesy::LatLong2LocalUTM`` gives
  ``(x, y) = UTM(lat, lon) - UTM(LatOrigin, LongOrigin)`` in the WGS84 UTM zone of the origin.
  That is *not* our local transverse Mercator: it has scale 0.9996 and is rotated by the UTM
  grid convergence (about 1.5 deg at Portsmouth, zone 30), so ``map - (x0, y0)`` would be off
  by ~26 m at 1 km from the origin. :attr:`MoosFrame.UTM` (default) writes the exact MOOS
  local UTM coordinates; :attr:`MoosFrame.MAP` writes ``(x - x0_m, y - y0_m)`` (exact only in
  a flat-earth ``LatLong2LocalGrid`` sense near the origin). The origin is the georef centre.
* **No georef** (``map.georef`` null): geographic formats raise :class:`ExportError`;
  ``PARQUET`` and ``CSV`` are written without the ``lat_deg``/``lon_deg`` columns.
* All files are written atomically (temporary file in the target folder + ``os.replace``).
"""

from __future__ import annotations

import datetime as _dt
import enum
import io
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError
from usvswarm.fileio import write_bytes
from usvswarm.maps.grid import GeoReference

__all__ = [
    "ALL",
    "DEFAULT_START_TIME",
    "ExportFormat",
    "ExportOptions",
    "MoosFrame",
    "export_run",
    "formation_offsets",
    "moos_local_xy",
    "offset_route",
    "parse_formats",
    "utm_zone",
]


class ExportFormat(enum.Enum):
    """Output formats of :func:`export_run`."""

    GEOJSON = "geojson"
    GPX = "gpx"
    KML = "kml"
    QGC_WPL = "qgc_wpl"
    MOOS = "moos"
    PARQUET = "parquet"
    CSV = "csv"


ALL: tuple[ExportFormat, ...] = tuple(ExportFormat)
GEO_FORMATS = frozenset(
    {ExportFormat.GEOJSON, ExportFormat.GPX, ExportFormat.KML, ExportFormat.QGC_WPL,
     ExportFormat.MOOS}
)
DEFAULT_START_TIME = _dt.datetime(2020, 1, 1, tzinfo=_dt.UTC)

_ALIASES = {
    "geojson": ExportFormat.GEOJSON, "json": ExportFormat.GEOJSON,
    "gpx": ExportFormat.GPX,
    "kml": ExportFormat.KML,
    "qgc_wpl": ExportFormat.QGC_WPL, "qgc": ExportFormat.QGC_WPL, "wpl": ExportFormat.QGC_WPL,
    "waypoints": ExportFormat.QGC_WPL, "mavlink": ExportFormat.QGC_WPL,
    "ardupilot": ExportFormat.QGC_WPL,
    "moos": ExportFormat.MOOS, "moos_ivp": ExportFormat.MOOS, "bhv": ExportFormat.MOOS,
    "parquet": ExportFormat.PARQUET,
    "csv": ExportFormat.CSV,
}


class MoosFrame(enum.Enum):
    """Local frame of MOOS-IvP ``points`` (see module docstring)."""

    UTM = "utm"  # exact CMOOSGeodesy::LatLong2LocalUTM coordinates
    MAP = "map"  # map metres minus the georef centre (flat approximation)


@dataclass(frozen=True)
class ExportOptions:
    """Options of :func:`export_run`; ``None`` means "from the run, else the documented default".

    start_time: UTC epoch of t = 0 (datetime or ISO-8601 string; naive means UTC).
    acceptance_radius_m: QGC param2 and MOOS ``capture_radius``, m (default 2 eta or 5 m).
    speed_mps: MOOS ``speed``, m/s (default scenario u*, else 1.0 m/s).
    path_spacing_m: minimum spacing of the reference-path vertices written to GeoJSON/GPX/KML,
        m (path.csv rows are subsampled, first and last kept); 0 writes every row.
    route_spacing_m: if set, vehicle routes resample the smooth path at this spacing (m)
        instead of using the planner's waypoints.
    offset_routes: shift each vehicle's route by its mean formation offset.
    offset_tail_fraction: fraction (0, 1] of the run, at its end, averaged for the offset.
    moos_frame: local frame of MOOS ``points``.
    moos_slip_radius_m: MOOS ``slip_radius``, m (default 3 x capture radius).
    """

    start_time: _dt.datetime | str | None = None
    acceptance_radius_m: float | None = None
    speed_mps: float | None = None
    path_spacing_m: float = 5.0
    route_spacing_m: float | None = None
    offset_routes: bool = True
    offset_tail_fraction: float = 0.5
    moos_frame: MoosFrame = MoosFrame.UTM
    moos_slip_radius_m: float | None = None

    def __post_init__(self):
        for name in ("acceptance_radius_m", "speed_mps", "route_spacing_m", "moos_slip_radius_m"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ExportError(f"ExportOptions.{name} must be a positive number, got {v!r}")
        if not (np.isfinite(self.path_spacing_m) and self.path_spacing_m >= 0):
            raise ExportError(
                f"ExportOptions.path_spacing_m must be >= 0, got {self.path_spacing_m!r}"
            )
        if not (0 < self.offset_tail_fraction <= 1):
            raise ExportError(
                "ExportOptions.offset_tail_fraction must be in (0, 1], got "
                f"{self.offset_tail_fraction!r}"
            )
        if not isinstance(self.moos_frame, MoosFrame):
            raise ExportError(
                f"ExportOptions.moos_frame must be a MoosFrame, got {self.moos_frame!r}"
            )
        if self.start_time is not None:
            _parse_time(self.start_time, "ExportOptions.start_time")


# ---------------------------------------------------------------------------------------
# format selection


def parse_formats(spec) -> tuple[ExportFormat, ...]:
    """``"geojson,gpx"`` / ``"all"`` / an ExportFormat / an iterable of these -> formats.

    Case-insensitive, ``-`` and ``_`` alike, duplicates removed (first order kept).

    >>> parse_formats("GPX, qgc-wpl")
    (<ExportFormat.GPX: 'gpx'>, <ExportFormat.QGC_WPL: 'qgc_wpl'>)
    >>> len(parse_formats("all")) == len(ExportFormat)
    True
    """
    if isinstance(spec, ExportFormat):
        return (spec,)
    if isinstance(spec, str):
        tokens = [tok.strip() for tok in spec.split(",")]
    elif isinstance(spec, Iterable):
        tokens = list(spec)
    else:
        raise ExportError(f"export formats must be a string or a list of formats, got {spec!r}")
    out: list[ExportFormat] = []
    for tok in tokens:
        if isinstance(tok, ExportFormat):
            fmts = [tok]
        elif isinstance(tok, str):
            key = tok.strip().lower().replace("-", "_").replace(" ", "_")
            if key == "all":
                fmts = list(ALL)
            elif key in _ALIASES:
                fmts = [_ALIASES[key]]
            else:
                valid = ", ".join(f.value for f in ExportFormat)
                raise ExportError(f"unknown export format {tok!r} (valid: {valid}, all)")
        else:
            raise ExportError(f"unknown export format {tok!r}")
        for f in fmts:
            if f not in out:
                out.append(f)
    if not out:
        raise ExportError(f"no export format given in {spec!r}")
    return tuple(out)


# ---------------------------------------------------------------------------------------
# pure helpers (arrays in, arrays out)


def formation_offsets(positions, active, path_xy, path_psi, tail_fraction: float = 0.5):
    """Mean offset of each vehicle from the barycentre in the path frame -> (N, 2) [along, cross] m.

    positions (T, N, 2) m, active (T, N) bool, path samples ``path_xy`` (S, 2) with tangent
    angle ``path_psi`` (S,) rad. At each sample the barycentre of the active vehicles is
    projected on the nearest path sample, and ``d_i = x_i - x_bar`` is rotated into that
    sample's frame: ``along = d . t``, ``cross = d . n`` with ``t = (cos psi, sin psi)`` and
    ``n = (-sin psi, cos psi)`` (left positive, as ``ParametricPath.nearest``). The mean is
    over the last ``tail_fraction`` of the samples where the vehicle is active (NaN if never).
    """
    pos = np.asarray(positions, float)
    act = np.asarray(active, bool) & np.all(np.isfinite(pos), axis=-1)
    path_xy = np.asarray(path_xy, float).reshape(-1, 2)
    psi = np.asarray(path_psi, float).ravel()
    T, N = act.shape
    cnt = act.sum(axis=1)
    ok = cnt > 0
    if T == 0 or not ok.any():
        return np.full((N, 2), np.nan)
    first = int(math.floor((1.0 - tail_fraction) * T))
    sel = np.zeros(T, bool)
    sel[min(first, T - 1):] = True
    sel &= ok
    pos = pos[sel]
    act = act[sel]
    masked = np.where(act[..., None], pos, 0.0)
    bary = masked.sum(axis=1) / act.sum(axis=1)[:, None]
    from scipy.spatial import cKDTree

    _, k = cKDTree(path_xy).query(bary)
    c, s = np.cos(psi[k]), np.sin(psi[k])
    d = pos - bary[:, None, :]
    along = d[..., 0] * c[:, None] + d[..., 1] * s[:, None]
    cross = -d[..., 0] * s[:, None] + d[..., 1] * c[:, None]
    n = act.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_along = np.where(act, along, 0.0).sum(axis=0) / n
        mean_cross = np.where(act, cross, 0.0).sum(axis=0) / n
    out = np.column_stack([mean_along, mean_cross])
    out[n == 0] = np.nan
    return out


def offset_route(waypoints_xy, psi_rad, offset_along_cross):
    """Waypoints shifted by a path-frame offset: ``w_k + R(psi_k) [along, cross]`` -> (M, 2) m."""
    w = np.asarray(waypoints_xy, float).reshape(-1, 2)
    psi = np.broadcast_to(np.asarray(psi_rad, float), (w.shape[0],))
    a, cr = (float(v) for v in np.asarray(offset_along_cross, float).ravel()[:2])
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([w[:, 0] + a * c - cr * s, w[:, 1] + a * s + cr * c])


def utm_zone(lat_deg: float, lon_deg: float) -> int:
    """WGS84 UTM zone number, with the Norway (32V) and Svalbard exceptions (as MOOS LLtoUTM)."""
    lon = (lon_deg + 180.0) % 360.0 - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat_deg < 84.0:
        for lo, hi, z in ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37)):
            if lo <= lon < hi:
                zone = z
    return min(zone, 60)


def _utm_transformer(lat0_deg: float, lon0_deg: float):
    from pyproj import Transformer

    south = " +south" if lat0_deg < 0 else ""
    crs = f"+proj=utm +zone={utm_zone(lat0_deg, lon0_deg)}{south} +ellps=WGS84 +units=m +no_defs"
    return Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def moos_local_xy(lon_deg, lat_deg, lat_origin_deg: float, lon_origin_deg: float):
    """MOOS-IvP local coordinates (m): ``UTM(lat, lon) - UTM(origin)`` in the origin's zone.

    Implements ``CMOOSGeodesy::LatLong2LocalUTM`` (x = metres east, y = metres north).
    """
    tr = _utm_transformer(lat_origin_deg, lon_origin_deg)
    e0, n0 = tr.transform(lon_origin_deg, lat_origin_deg)
    e, n = tr.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
    return np.asarray(e) - e0, np.asarray(n) - n0


# ---------------------------------------------------------------------------------------
# reading the run folder


@dataclass(frozen=True)
class _Run:
    run_dir: Path
    plan: dict
    georef: GeoReference | None
    traj: object  # pandas.DataFrame
    path: object  # pandas.DataFrame
    scenario: dict


_TRAJ_REQUIRED = ("t", "vehicle", "x_m", "y_m")
_PATH_REQUIRED = ("s_m", "x_m", "y_m", "psi_rad")


def _fail(path: Path, what: str):
    raise ExportError(f"{path}: {what}")


def _read_csv(path: Path, required: tuple[str, ...]):
    import pandas as pd

    if not path.is_file():
        _fail(path, "file not found")
    try:
        df = pd.read_csv(path)
    except Exception as exc:  # pandas raises several types
        _fail(path, f"cannot be read as CSV ({type(exc).__name__}: {exc})".replace("\n", " "))
    missing = [c for c in required if c not in df.columns]
    if missing:
        _fail(path, f"missing column(s) {', '.join(missing)}")
    if len(df) == 0:
        _fail(path, "no rows")
    for c in required:
        vals = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        bad = ~np.isfinite(vals)
        if c in ("t", "vehicle", "s_m") and bad.any():
            _fail(path, f"column {c} has a non-numeric value {df[c][bad].iloc[0]!r}")
        df[c] = vals
    return df


def _read_georef(plan: dict, plan_path: Path) -> GeoReference | None:
    m = plan.get("map")
    if not isinstance(m, dict):
        _fail(plan_path, "missing key 'map' (an object)")
    if "georef" not in m:
        _fail(plan_path, "missing key 'map.georef'")
    g = m["georef"]
    if g is None:
        return None
    if not isinstance(g, dict):
        _fail(plan_path, f"key 'map.georef' must be an object or null, got {g!r}")
    vals = {}
    for key in ("lat0_deg", "lon0_deg", "x0_m", "y0_m"):
        if key not in g:
            _fail(plan_path, f"missing key 'map.georef.{key}'")
        v = g[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            _fail(plan_path, f"key 'map.georef.{key}' must be a finite number, got {v!r}")
        vals[key] = float(v)
    if not -90.0 <= vals["lat0_deg"] <= 90.0:
        _fail(plan_path, f"key 'map.georef.lat0_deg' out of [-90, 90]: {vals['lat0_deg']!r}")
    if not -180.0 <= vals["lon0_deg"] <= 180.0:
        _fail(plan_path, f"key 'map.georef.lon0_deg' out of [-180, 180]: {vals['lon0_deg']!r}")
    return GeoReference(**vals)


def _load_run(run_dir) -> _Run:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExportError(f"{run_dir}: run folder not found")
    plan_path = run_dir / "plan.json"
    if not plan_path.is_file():
        _fail(plan_path, "file not found")
    try:
        plan = json.loads(plan_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        _fail(plan_path, f"invalid JSON ({exc})")
    if not isinstance(plan, dict):
        _fail(plan_path, "top level must be a JSON object")
    georef = _read_georef(plan, plan_path)
    wps = plan.get("waypoints_m")
    if wps is not None:
        try:
            arr = np.asarray(wps, float)
        except (TypeError, ValueError):
            _fail(plan_path, f"key 'waypoints_m' must be a list of [x, y], got {wps!r}"[:200])
        if arr.size and (arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all()):
            _fail(plan_path, "key 'waypoints_m' must be a list of finite [x, y] pairs")
    traj = _read_csv(run_dir / "trajectories.csv", _TRAJ_REQUIRED)
    vid = traj["vehicle"].to_numpy(float)
    if np.any(vid != np.round(vid)) or np.any(vid < 0):
        bad = vid[(vid != np.round(vid)) | (vid < 0)][0]
        _fail(run_dir / "trajectories.csv", f"column vehicle must hold ids >= 0, got {bad!r}")
    traj["vehicle"] = vid.astype(np.int64)
    traj = traj.sort_values(["vehicle", "t"], kind="stable").reset_index(drop=True)
    path = _read_csv(run_dir / "path.csv", _PATH_REQUIRED)
    pxy = path[["x_m", "y_m"]].to_numpy(float)
    if not np.isfinite(pxy).all():
        _fail(run_dir / "path.csv", "non-finite x_m/y_m")
    scen: dict = {}
    scen_path = run_dir / "scenario.toml"
    if scen_path.is_file():
        import tomllib

        try:
            scen = tomllib.loads(scen_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            _fail(scen_path, f"invalid TOML ({exc})")
    return _Run(run_dir, plan, georef, traj, path, scen)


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


def _parse_time(value, where: str) -> _dt.datetime:
    if isinstance(value, _dt.datetime):
        t = value
    elif isinstance(value, str):
        try:
            t = _dt.datetime.fromisoformat(value.strip().replace("Z", "+00:00"))
        except ValueError:
            raise ExportError(f"{where}: not an ISO-8601 time: {value!r}") from None
    else:
        raise ExportError(f"{where}: expected an ISO-8601 time, got {value!r}")
    if t.tzinfo is None:
        t = t.replace(tzinfo=_dt.UTC)
    return t.astimezone(_dt.UTC)


def _positive(value, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ExportError(f"{where} must be a positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class _Settings:
    start: _dt.datetime
    accept_m: float
    speed_mps: float


def _settings(run: _Run, opt: ExportOptions) -> _Settings:
    scen_file = run.run_dir / "scenario.toml"
    if opt.start_time is not None:
        start = _parse_time(opt.start_time, "ExportOptions.start_time")
    else:
        raw = _find(run.scenario, ("start_time_utc", "start_time"))
        where = f"{scen_file}: key start_time_utc"
        if raw is None:
            raw = run.plan.get("start_time_utc")
            where = f"{run.run_dir / 'plan.json'}: key 'start_time_utc'"
        start = DEFAULT_START_TIME if raw is None else _parse_time(raw, where)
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
    return _Settings(start, float(accept), float(speed))


# ---------------------------------------------------------------------------------------
# derived geometry


def _vehicle_tracks(run: _Run) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """vehicle id -> (t (K,), xy (K, 2)) finite samples, time ordered."""
    out = {}
    for vid, g in run.traj.groupby("vehicle", sort=True):
        t = g["t"].to_numpy(float)
        xy = g[["x_m", "y_m"]].to_numpy(float)
        ok = np.isfinite(xy).all(axis=1)
        if not ok.any():
            _fail(run.run_dir / "trajectories.csv", f"vehicle {int(vid)} has no finite x_m/y_m")
        out[int(vid)] = (t[ok], xy[ok])
    return out


def _arrays(run: _Run):
    """(T, N, 2) positions and (T, N) active on the union of sample times; vehicle ids."""
    df = run.traj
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


def _path_arrays(run: _Run):
    p = run.path
    return p["s_m"].to_numpy(float), p[["x_m", "y_m"]].to_numpy(float), p["psi_rad"].to_numpy(float)


def _subsample_idx(s: np.ndarray, spacing_m: float) -> np.ndarray:
    """Indices of path rows at least ``spacing_m`` apart in s; first and last always kept."""
    n = s.size
    if spacing_m <= 0 or n <= 2:
        return np.arange(n)
    keep = [0]
    last = s[0]
    for i in range(1, n - 1):  # path.csv has a few thousand rows: a cheap O(n) pass
        if s[i] - last >= spacing_m:
            keep.append(i)
            last = s[i]
    keep.append(n - 1)
    return np.asarray(keep)


def _route_base(run: _Run, opt: ExportOptions):
    """Base route (M, 2) m and tangent angle at each point (M,) rad."""
    s, pxy, psi = _path_arrays(run)
    if opt.route_spacing_m is not None:
        idx = _subsample_idx(s, opt.route_spacing_m)
        return pxy[idx], psi[idx]
    wps = run.plan.get("waypoints_m")
    if wps is not None and len(wps) >= 2:
        w = np.asarray(wps, float).reshape(-1, 2)
    else:
        w = pxy[[0, -1]] if len(pxy) > 1 else pxy
    from scipy.spatial import cKDTree

    _, k = cKDTree(pxy).query(w)
    return w, psi[k]


def _vehicle_routes(run: _Run, opt: ExportOptions) -> dict[int, np.ndarray]:
    """vehicle id -> planned route (M, 2) map metres (see module docstring)."""
    base, psi = _route_base(run, opt)
    ids, pos, act = _arrays(run)
    if opt.offset_routes:
        _, pxy, ppsi = _path_arrays(run)
        off = formation_offsets(pos, act, pxy, ppsi, opt.offset_tail_fraction)
    else:
        off = np.zeros((ids.size, 2))
    routes = {}
    for i, vid in enumerate(ids):
        o = off[i] if np.isfinite(off[i]).all() else np.zeros(2)
        routes[int(vid)] = offset_route(base, psi, o)
    return routes


def _lonlat(georef: GeoReference, xy: np.ndarray):
    lon, lat = georef.xy_to_lonlat(xy[:, 0], xy[:, 1])
    return np.atleast_1d(lon), np.atleast_1d(lat)


def _iso(start: _dt.datetime, t_s: float) -> str:
    t = start + _dt.timedelta(seconds=float(t_s))
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


# ---------------------------------------------------------------------------------------
# atomic writing


def _xml_bytes(root: ET.Element) -> bytes:
    ET.indent(root, space=" ")
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    return buf.getvalue()


def _fmt(v: float, nd: int) -> str:
    return f"{float(v):.{nd}f}"


# ---------------------------------------------------------------------------------------
# writers

_LL_DEC = 9  # decimal places of degrees: 1e-9 deg ~ 0.1 mm


def _write_geojson(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    feats = []
    for vid, (t, xy) in _vehicle_tracks(run).items():
        lon, lat = _lonlat(g, xy)
        coords = [[round(float(a), _LL_DEC), round(float(b), _LL_DEC)] for a, b in zip(lon, lat)]
        geom = ({"type": "LineString", "coordinates": coords} if len(coords) >= 2
                else {"type": "Point", "coordinates": coords[0]})
        feats.append({
            "type": "Feature",
            "geometry": geom,
            "properties": {
                "kind": "track", "vehicle": vid, "n_samples": len(coords),
                "start_time_s": float(t[0]), "end_time_s": float(t[-1]),
                "start_time_utc": _iso(st.start, t[0]), "end_time_utc": _iso(st.start, t[-1]),
            },
        })
    s, pxy, _ = _path_arrays(run)
    idx = _subsample_idx(s, opt.path_spacing_m)
    lon, lat = _lonlat(g, pxy[idx])
    feats.append({
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": [
            [round(float(a), _LL_DEC), round(float(b), _LL_DEC)] for a, b in zip(lon, lat)]},
        "properties": {"kind": "reference_path", "length_m": float(s[-1] - s[0])},
    })
    wps = run.plan.get("waypoints_m") or []
    if wps:
        lon, lat = _lonlat(g, np.asarray(wps, float).reshape(-1, 2))
        for k, (a, b) in enumerate(zip(lon, lat)):
            feats.append({
                "type": "Feature",
                "geometry": {"type": "Point",
                             "coordinates": [round(float(a), _LL_DEC), round(float(b), _LL_DEC)]},
                "properties": {"kind": "waypoint", "index": k},
            })
    doc = {"type": "FeatureCollection", "features": feats}
    return [write_bytes(out / "tracks.geojson", json.dumps(doc, separators=(",", ":")))]


_GPX_NS = "http://www.topografix.com/GPX/1/1"


def _write_gpx(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    root = ET.Element("gpx", {
        "version": "1.1", "creator": "usvswarm", "xmlns": _GPX_NS,
        "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
        "xsi:schemaLocation": f"{_GPX_NS} {_GPX_NS}/gpx.xsd",
    })
    meta = ET.SubElement(root, "metadata")
    ET.SubElement(meta, "name").text = str(run.plan.get("map", {}).get("name", run.run_dir.name))
    ET.SubElement(meta, "time").text = _iso(st.start, 0.0)
    wps = run.plan.get("waypoints_m") or []
    if wps:
        lon, lat = _lonlat(g, np.asarray(wps, float).reshape(-1, 2))
        for k, (a, b) in enumerate(zip(lon, lat)):
            w = ET.SubElement(root, "wpt", {"lat": _fmt(b, _LL_DEC), "lon": _fmt(a, _LL_DEC)})
            ET.SubElement(w, "name").text = f"WP{k}"
    rte = ET.SubElement(root, "rte")
    ET.SubElement(rte, "name").text = "reference path"
    s, pxy, _ = _path_arrays(run)
    lon, lat = _lonlat(g, pxy[_subsample_idx(s, opt.path_spacing_m)])
    for a, b in zip(lon, lat):
        ET.SubElement(rte, "rtept", {"lat": _fmt(b, _LL_DEC), "lon": _fmt(a, _LL_DEC)})
    for vid, (t, xy) in _vehicle_tracks(run).items():
        trk = ET.SubElement(root, "trk")
        ET.SubElement(trk, "name").text = f"vehicle {vid}"
        ET.SubElement(trk, "number").text = str(vid)
        seg = ET.SubElement(trk, "trkseg")
        lon, lat = _lonlat(g, xy)
        for ti, a, b in zip(t, lon, lat):
            p = ET.SubElement(seg, "trkpt", {"lat": _fmt(b, _LL_DEC), "lon": _fmt(a, _LL_DEC)})
            ET.SubElement(p, "time").text = _iso(st.start, ti)
    return [write_bytes(out / "tracks.gpx", _xml_bytes(root))]


_KML_NS = "http://www.opengis.net/kml/2.2"
# KML colours are aabbggrr; matplotlib tab10 order
_KML_COLOURS = ("ffb4771f", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c",
                "ffc277e3", "ff7f7f7f", "ff22bdbc", "ffcfbe17")


def _kml_coords(lon, lat) -> str:
    return " ".join(f"{_fmt(a, _LL_DEC)},{_fmt(b, _LL_DEC)},0" for a, b in zip(lon, lat))


def _write_kml(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    root = ET.Element("kml", {"xmlns": _KML_NS})
    doc = ET.SubElement(root, "Document")
    ET.SubElement(doc, "name").text = f"usvswarm run {run.run_dir.name}"
    tracks = _vehicle_tracks(run)

    def style(sid, colour, width):
        el = ET.SubElement(doc, "Style", {"id": sid})
        ls = ET.SubElement(el, "LineStyle")
        ET.SubElement(ls, "color").text = colour
        ET.SubElement(ls, "width").text = str(width)
        ic = ET.SubElement(el, "IconStyle")
        ET.SubElement(ic, "color").text = colour

    style("reference_path", "ffffffff", 3)
    style("waypoint", "ff00ffff", 1)
    for vid in tracks:
        style(f"vehicle_{vid}", _KML_COLOURS[vid % len(_KML_COLOURS)], 2)

    def line(parent, name, sid, lon, lat, desc=None):
        pm = ET.SubElement(parent, "Placemark")
        ET.SubElement(pm, "name").text = name
        if desc:
            ET.SubElement(pm, "description").text = desc
        ET.SubElement(pm, "styleUrl").text = f"#{sid}"
        ls = ET.SubElement(pm, "LineString")
        ET.SubElement(ls, "tessellate").text = "1"
        ET.SubElement(ls, "altitudeMode").text = "clampToGround"
        ET.SubElement(ls, "coordinates").text = _kml_coords(lon, lat)

    s, pxy, _ = _path_arrays(run)
    lon, lat = _lonlat(g, pxy[_subsample_idx(s, opt.path_spacing_m)])
    line(doc, "reference path", "reference_path", lon, lat, f"length {s[-1] - s[0]:.1f} m")
    folder = ET.SubElement(doc, "Folder")
    ET.SubElement(folder, "name").text = "vehicles"
    for vid, (t, xy) in tracks.items():
        lon, lat = _lonlat(g, xy)
        if len(lon) == 1:
            lon, lat = np.repeat(lon, 2), np.repeat(lat, 2)
        line(folder, f"vehicle {vid}", f"vehicle_{vid}", lon, lat,
             f"{_iso(st.start, t[0])} to {_iso(st.start, t[-1])}")
    wps = run.plan.get("waypoints_m") or []
    if wps:
        wf = ET.SubElement(doc, "Folder")
        ET.SubElement(wf, "name").text = "waypoints"
        lon, lat = _lonlat(g, np.asarray(wps, float).reshape(-1, 2))
        for k, (a, b) in enumerate(zip(lon, lat)):
            pm = ET.SubElement(wf, "Placemark")
            ET.SubElement(pm, "name").text = f"WP{k}"
            ET.SubElement(pm, "styleUrl").text = "#waypoint"
            pt = ET.SubElement(pm, "Point")
            ET.SubElement(pt, "coordinates").text = _kml_coords([a], [b])
    return [write_bytes(out / "tracks.kml", _xml_bytes(root))]


# MAVLink: MAV_FRAME_GLOBAL = 0, MAV_FRAME_GLOBAL_RELATIVE_ALT = 3, MAV_CMD_NAV_WAYPOINT = 16
_MAV_FRAME_GLOBAL = 0
_MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
_MAV_CMD_NAV_WAYPOINT = 16


def _wpl_row(seq, current, frame, lat, lon, param2=0.0) -> str:
    cols = [str(seq), str(current), str(frame), str(_MAV_CMD_NAV_WAYPOINT),
            "0", _fmt(param2, 3), "0", "0", _fmt(lat, 10), _fmt(lon, 10), "0", "1"]
    return "\t".join(cols)


def _write_qgc(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    tracks = _vehicle_tracks(run)
    files = []
    for vid, route in _vehicle_routes(run, opt).items():
        _, xy = tracks[vid]
        hlon, hlat = _lonlat(g, xy[:1])
        rlon, rlat = _lonlat(g, route)
        lines = ["QGC WPL 110", _wpl_row(0, 1, _MAV_FRAME_GLOBAL, hlat[0], hlon[0])]
        for k, (a, b) in enumerate(zip(rlon, rlat), start=1):
            lines.append(_wpl_row(k, 0, _MAV_FRAME_GLOBAL_RELATIVE_ALT, b, a, st.accept_m))
        files.append(write_bytes(out / "missions" / f"vehicle_{vid}.waypoints",
                                   "\n".join(lines) + "\n"))
    return files


def _write_moos(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    lat0, lon0 = g.lat0_deg, g.lon0_deg
    slip = opt.moos_slip_radius_m if opt.moos_slip_radius_m is not None else 3.0 * st.accept_m
    files = []
    frame_note = {
        MoosFrame.UTM: "MOOS local UTM (CMOOSGeodesy::LatLong2LocalUTM, zone "
                       f"{utm_zone(lat0, lon0)}) about LatOrigin/LongOrigin",
        MoosFrame.MAP: "map metres minus the georef centre (flat approximation)",
    }[opt.moos_frame]
    for vid, route in _vehicle_routes(run, opt).items():
        if opt.moos_frame is MoosFrame.UTM:
            lon, lat = _lonlat(g, route)
            x, y = moos_local_xy(lon, lat, lat0, lon0)
        else:
            x, y = route[:, 0] - g.x0_m, route[:, 1] - g.y0_m
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        pts = ":".join(f"{_fmt(a, 3)},{_fmt(b, 3)}" for a, b in zip(x, y))
        text = "\n".join([
            f"// usvswarm: planned route of vehicle {vid}; points in {frame_note}",
            f"// LatOrigin = {lat0!r}, LongOrigin = {lon0!r} (see origin.moos)",
            "Behavior = BHV_Waypoint",
            "{",
            f"  name           = waypt_usv_{vid}",
            "  pwt            = 100",
            "  condition      = DEPLOY = true",
            "  endflag        = RETURN = true",
            "  updates        = WPT_UPDATE",
            "  // speed: formation speed u*, m/s; capture/slip radius: m",
            f"  speed          = {_fmt(st.speed_mps, 3)}",
            f"  capture_radius = {_fmt(st.accept_m, 3)}",
            f"  slip_radius    = {_fmt(slip, 3)}",
            "  repeat         = 0",
            f"  points         = {pts}",
            "}",
            "",
        ])
        files.append(write_bytes(out / "moos" / f"usv_{vid}.bhv", text))
    origin = "\n".join([
        "// usvswarm: MOOS local origin = the map's georeference centre (WGS84)",
        f"LatOrigin  = {lat0!r}",
        f"LongOrigin = {lon0!r}",
        "",
    ])
    files.append(write_bytes(out / "moos" / "origin.moos", origin))
    return files


def _geo_table(run: _Run, df):
    df = df.copy()
    if run.georef is not None:
        xy = df[["x_m", "y_m"]].to_numpy(float)
        ok = np.isfinite(xy).all(axis=1)
        lat = np.full(len(df), np.nan)
        lon = np.full(len(df), np.nan)
        if ok.any():
            lo, la = _lonlat(run.georef, xy[ok])
            lon[ok], lat[ok] = lo, la
        df["lat_deg"] = lat
        df["lon_deg"] = lon
    return df


def _write_parquet(run, st, opt, out: Path) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(_geo_table(run, run.traj), preserve_index=False)
    table = table.replace_schema_metadata({
        **(table.schema.metadata or {}),
        b"usvswarm.georef": json.dumps(run.plan["map"]["georef"]).encode(),
        b"usvswarm.start_time_utc": _iso(st.start, 0.0).encode(),
    })
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf)
    return [write_bytes(out / "trajectories.parquet", buf.getvalue().to_pybytes())]


def _write_csv(run, st, opt, out: Path) -> list[Path]:
    files = []
    for name, df in (("trajectories_wgs84.csv", run.traj), ("path_wgs84.csv", run.path)):
        files.append(write_bytes(out / name, _geo_table(run, df).to_csv(
            index=False, float_format="%.10g")))
    return files


_WRITERS = {
    ExportFormat.GEOJSON: _write_geojson,
    ExportFormat.GPX: _write_gpx,
    ExportFormat.KML: _write_kml,
    ExportFormat.QGC_WPL: _write_qgc,
    ExportFormat.MOOS: _write_moos,
    ExportFormat.PARQUET: _write_parquet,
    ExportFormat.CSV: _write_csv,
}


def export_run(run_dir, formats=ALL, out_dir=None,
               options: ExportOptions | None = None) -> dict[ExportFormat, list[Path]]:
    """Export a run folder; returns the written files per format.

    ``formats``: an ExportFormat, an iterable of them, or a string for :func:`parse_formats`.
    ``out_dir`` defaults to ``run_dir/export``. Raises :class:`ExportError` (one line naming
    the file and key) for a missing/invalid run folder, or a plan without ``map.georef`` when a
    geographic format is requested. All inputs are validated before anything is written.
    """
    fmts = parse_formats(formats)
    opt = options if options is not None else ExportOptions()
    if not isinstance(opt, ExportOptions):
        raise ExportError(f"options must be an ExportOptions, got {opt!r}")
    run = _load_run(run_dir)
    if run.georef is None:
        geo = [f.value for f in fmts if f in GEO_FORMATS]
        if geo:
            raise ExportError(
                f"{run.run_dir / 'plan.json'}: key 'map.georef' is null; formats "
                f"{', '.join(geo)} need a georeferenced map"
            )
    st = _settings(run, opt)
    out = Path(out_dir) if out_dir is not None else run.run_dir / "export"
    return {f: _WRITERS[f](run, st, opt, out) for f in fmts}
