"""What to export and how: the format enum, its CLI aliases and :class:`ExportOptions`."""

from __future__ import annotations

import datetime as _dt
import enum
import math
from collections.abc import Iterable
from dataclasses import dataclass

from usvswarm.errors import ExportError


class ExportFormat(enum.Enum):
    """Output formats of :func:`usvswarm.export.export_run`."""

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
    """Local frame of MOOS-IvP ``points`` (see the :mod:`usvswarm.export` docstring)."""

    UTM = "utm"  # exact CMOOSGeodesy::LatLong2LocalUTM coordinates
    MAP = "map"  # map metres minus the georef centre (flat approximation)


def parse_time(value, where: str) -> _dt.datetime:
    """ISO-8601 string or datetime -> aware UTC datetime (naive means UTC)."""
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
            if v is not None and not (_finite(v) and v > 0):
                raise ExportError(f"ExportOptions.{name} must be a positive number, got {v!r}")
        if not (_finite(self.path_spacing_m) and self.path_spacing_m >= 0):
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
            parse_time(self.start_time, "ExportOptions.start_time")


def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except TypeError:
        return False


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
