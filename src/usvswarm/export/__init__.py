"""Exports of a run folder to GIS, GPS, autopilot and MOOS-IvP formats (issue #5).

``export_run(run_dir)`` reads ``plan.json``, ``trajectories.csv`` and ``path.csv`` (and,
optionally, ``scenario.toml`` and ``ships.csv``) of a run folder (see ``docs/INTERFACES.md``) and writes into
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
* **Ships** (``ships.csv``: ``t, ship, x_m, y_m, course_rad, speed_mps``, optional): GeoJSON,
  GPX and KML carry one track per ship after the vehicles' tracks, named by ``ship`` (an
  integer id ``3`` reads ``ship 3``). Without the file every output is unchanged.
* All files are written atomically (temporary file in the target folder + ``os.replace``).

Package layout (one module per concern):

=====================  ==============================================================
``options``            formats, aliases, :class:`ExportOptions`, :class:`MoosFrame`
``rundir``             reading and validating the run folder; settings; cached tracks
``geodesy``            map metres <-> lon/lat, MOOS local UTM, UTC time stamps
``routes``             formation offsets and per-vehicle routes (QGC, MOOS)
``tracks``             GeoJSON / GPX / KML (with :mod:`~usvswarm.export.xmltext`)
``missions``           QGC WPL / MOOS-IvP
``tables``             Parquet / CSV
=====================  ==============================================================

A new format: a ``write_x(run, settings, options, out_dir) -> list[Path]`` in the module of
its family, a member of :class:`ExportFormat` (and its aliases), and one line in
``_WRITERS`` below.
"""

from __future__ import annotations

from pathlib import Path

from usvswarm.errors import ExportError
from usvswarm.export.geodesy import moos_local_xy, utm_zone
from usvswarm.export.missions import write_moos, write_qgc
from usvswarm.export.options import (
    ALL,
    DEFAULT_START_TIME,
    GEO_FORMATS,
    ExportFormat,
    ExportOptions,
    MoosFrame,
    parse_formats,
)
from usvswarm.export.routes import formation_offsets, offset_route
from usvswarm.export.rundir import load_run, settings
from usvswarm.export.tables import write_csv, write_parquet
from usvswarm.export.tracks import write_geojson, write_gpx, write_kml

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

_WRITERS = {
    ExportFormat.GEOJSON: write_geojson,
    ExportFormat.GPX: write_gpx,
    ExportFormat.KML: write_kml,
    ExportFormat.QGC_WPL: write_qgc,
    ExportFormat.MOOS: write_moos,
    ExportFormat.PARQUET: write_parquet,
    ExportFormat.CSV: write_csv,
}
_TRACK_FORMATS = frozenset({ExportFormat.GEOJSON, ExportFormat.GPX, ExportFormat.KML,
                            ExportFormat.QGC_WPL})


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
    run = load_run(run_dir)
    if run.georef is None:
        geo = [f.value for f in fmts if f in GEO_FORMATS]
        if geo:
            raise ExportError(
                f"{run.run_dir / 'plan.json'}: key 'map.georef' is null; formats "
                f"{', '.join(geo)} need a georeferenced map"
            )
    st = settings(run, opt)
    if any(f in _TRACK_FORMATS for f in fmts):
        _ = run.vehicle_tracks  # a vehicle without positions fails before anything is written
    out = Path(out_dir) if out_dir is not None else run.run_dir / "export"
    return {f: _WRITERS[f](run, st, opt, out) for f in fmts}
