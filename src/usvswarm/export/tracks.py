"""Vector track formats: GeoJSON (RFC 7946), GPX 1.1 and KML 2.2.

Each file carries, in order: one track per vehicle, one track per ship (only when the run
folder has ``ships.csv``: ``t, ship, x_m, y_m, course_rad, speed_mps``; the track is named
by ``ship``), the reference path (subsampled every ``path_spacing_m``) and the planner's
waypoints. Without ``ships.csv`` the files are exactly those of earlier versions.

Adding a kind of moving object means giving :class:`~usvswarm.export.rundir.Run` a list of
:class:`~usvswarm.export.rundir.Track` and one loop per writer below.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from usvswarm.export import xmltext as X
from usvswarm.export.geodesy import iso, iso_times, lonlat
from usvswarm.export.routes import subsample_idx
from usvswarm.fileio import write_bytes

LL_DEC = 9  # decimal places of degrees: 1e-9 deg ~ 0.1 mm


def _deg(values: np.ndarray) -> list[str]:
    """Degrees as fixed ``.9f`` text (GPX/KML)."""
    return [f"{v:.{LL_DEC}f}" for v in values.tolist()]


def _rounded(lon: np.ndarray, lat: np.ndarray) -> list[list[float]]:
    """GeoJSON positions ``[lon, lat]`` rounded to ``LL_DEC`` decimals (Python's round)."""
    return [[round(a, LL_DEC), round(b, LL_DEC)] for a, b in zip(lon.tolist(), lat.tolist())]


def _track_lonlat(run, track):
    """lon, lat of a track's samples (once per run: GeoJSON, GPX and KML share them)."""
    return run.memo(("lonlat", track.kind, track.ident), lambda: lonlat(run.georef, track.xy))


def _path_lonlat(run, opt):
    s, pxy, _ = run.path_arrays
    lon, lat = lonlat(run.georef, pxy[subsample_idx(s, opt.path_spacing_m)])
    return s, lon, lat


# -- GeoJSON -------------------------------------------------------------------------------
def _track_feature(run, track, start) -> dict:
    lon, lat = _track_lonlat(run, track)
    coords = _rounded(lon, lat)
    geom = ({"type": "LineString", "coordinates": coords} if len(coords) >= 2
            else {"type": "Point", "coordinates": coords[0]})
    t = track.t
    props = ({"kind": "track", "vehicle": track.ident} if track.kind == "vehicle"
             else {"kind": "ship", "ship": track.ident})
    props.update({
        "n_samples": len(coords),
        "start_time_s": float(t[0]), "end_time_s": float(t[-1]),
        "start_time_utc": iso(start, t[0]), "end_time_utc": iso(start, t[-1]),
    })
    return {"type": "Feature", "geometry": geom, "properties": props}


def write_geojson(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    feats = [_track_feature(run, tr, st.start) for tr in run.vehicle_tracks.values()]
    feats += [_track_feature(run, tr, st.start) for tr in run.ship_tracks]
    s, lon, lat = _path_lonlat(run, opt)
    feats.append({
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": _rounded(lon, lat)},
        "properties": {"kind": "reference_path", "length_m": float(s[-1] - s[0])},
    })
    if run.waypoints is not None:
        lon, lat = lonlat(g, run.waypoints)
        for k, c in enumerate(_rounded(lon, lat)):
            feats.append({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": c},
                "properties": {"kind": "waypoint", "index": k},
            })
    doc = {"type": "FeatureCollection", "features": feats}
    return [write_bytes(out / "tracks.geojson", json.dumps(doc, separators=(",", ":")))]


# -- GPX -----------------------------------------------------------------------------------
GPX_NS = "http://www.topografix.com/GPX/1/1"


def _gpx_points(tag: str, lon, lat, times=None) -> X.Many:
    """``<rtept>``/``<trkpt>`` elements (with ``<time>`` if times are given)."""
    las, los = _deg(lat), _deg(lon)

    def render(level: int) -> list[str]:
        if times is None:
            return [f'<{tag} lat="{a}" lon="{b}" />' for a, b in zip(las, los)]
        inner, close = "\n" + X.INDENT * (level + 1), "\n" + X.INDENT * level
        return [f'<{tag} lat="{a}" lon="{b}">{inner}<time>{t}</time>{close}</{tag}>'
                for a, b, t in zip(las, los, times)]

    return X.Many(render)


def _gpx_track(root: X.El, run, track, start) -> None:
    trk = root.add("trk")
    trk.add("name", text=track.name)
    if track.kind == "vehicle":
        trk.add("number", text=str(track.ident))
    else:
        trk.add("type", text="ship")
    seg = trk.add("trkseg")
    lon, lat = _track_lonlat(run, track)
    seg.children.append(_gpx_points("trkpt", lon, lat, iso_times(start, track.t)))


def write_gpx(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    root = X.El("gpx", {
        "version": "1.1", "creator": "usvswarm", "xmlns": GPX_NS,
        "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
        "xsi:schemaLocation": f"{GPX_NS} {GPX_NS}/gpx.xsd",
    })
    meta = root.add("metadata")
    meta.add("name", text=str(run.plan.get("map", {}).get("name", run.run_dir.name)))
    meta.add("time", text=iso(st.start, 0.0))
    if run.waypoints is not None:
        lon, lat = lonlat(g, run.waypoints)
        for k, (a, b) in enumerate(zip(_deg(lon), _deg(lat))):
            root.add("wpt", {"lat": b, "lon": a}).add("name", text=f"WP{k}")
    rte = root.add("rte")
    rte.add("name", text="reference path")
    _, lon, lat = _path_lonlat(run, opt)
    rte.children.append(_gpx_points("rtept", lon, lat))
    for track in run.vehicle_tracks.values():
        _gpx_track(root, run, track, st.start)
    for track in run.ship_tracks:
        _gpx_track(root, run, track, st.start)
    return [write_bytes(out / "tracks.gpx", X.to_bytes(root))]


# -- KML -----------------------------------------------------------------------------------
KML_NS = "http://www.opengis.net/kml/2.2"
# KML colours are aabbggrr; matplotlib tab10 order
KML_COLOURS = ("ffb4771f", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c",
               "ffc277e3", "ff7f7f7f", "ff22bdbc", "ffcfbe17")
KML_SHIP_COLOUR = "ff0000ff"  # red


def kml_coords(lon, lat) -> str:
    return " ".join(f"{a},{b},0" for a, b in zip(_deg(np.asarray(lon, float)),
                                                   _deg(np.asarray(lat, float))))


def _kml_style(doc: X.El, sid: str, colour: str, width: int) -> None:
    el = doc.add("Style", {"id": sid})
    ls = el.add("LineStyle")
    ls.add("color", text=colour)
    ls.add("width", text=str(width))
    el.add("IconStyle").add("color", text=colour)


def _kml_line(parent: X.El, name, sid, lon, lat, desc=None) -> None:
    pm = parent.add("Placemark")
    pm.add("name", text=name)
    if desc:
        pm.add("description", text=desc)
    pm.add("styleUrl", text=f"#{sid}")
    ls = pm.add("LineString")
    ls.add("tessellate", text="1")
    ls.add("altitudeMode", text="clampToGround")
    ls.add("coordinates", text=kml_coords(lon, lat))


def _kml_tracks(doc: X.El, folder_name: str, tracks, run, start, style_of) -> None:
    folder = doc.add("Folder")
    folder.add("name", text=folder_name)
    for track in tracks:
        lon, lat = _track_lonlat(run, track)
        if len(lon) == 1:
            lon, lat = np.repeat(lon, 2), np.repeat(lat, 2)
        _kml_line(folder, track.name, style_of(track), lon, lat,
                  f"{iso(start, track.t[0])} to {iso(start, track.t[-1])}")


def write_kml(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    root = X.El("kml", {"xmlns": KML_NS})
    doc = root.add("Document")
    doc.add("name", text=f"usvswarm run {run.run_dir.name}")
    vehicles = run.vehicle_tracks
    ships = run.ship_tracks
    _kml_style(doc, "reference_path", "ffffffff", 3)
    _kml_style(doc, "waypoint", "ff00ffff", 1)
    for vid in vehicles:
        _kml_style(doc, f"vehicle_{vid}", KML_COLOURS[vid % len(KML_COLOURS)], 2)
    if ships:
        _kml_style(doc, "ship", KML_SHIP_COLOUR, 3)
    s, lon, lat = _path_lonlat(run, opt)
    _kml_line(doc, "reference path", "reference_path", lon, lat, f"length {s[-1] - s[0]:.1f} m")
    _kml_tracks(doc, "vehicles", vehicles.values(), run, st.start, lambda tr: f"vehicle_{tr.ident}")
    if ships:
        _kml_tracks(doc, "ships", ships, run, st.start, lambda tr: "ship")
    if run.waypoints is not None:
        wf = doc.add("Folder")
        wf.add("name", text="waypoints")
        lon, lat = lonlat(g, run.waypoints)
        for k, (a, b) in enumerate(zip(lon, lat)):
            pm = wf.add("Placemark")
            pm.add("name", text=f"WP{k}")
            pm.add("styleUrl", text="#waypoint")
            pm.add("Point").add("coordinates", text=kml_coords([a], [b]))
    return [write_bytes(out / "tracks.kml", X.to_bytes(root))]
