"""Autopilot mission files: QGC WPL 110 (ArduPilot Rover) and MOOS-IvP ``BHV_Waypoint``.

One route per vehicle (:func:`usvswarm.export.routes.vehicle_routes`, computed once and
shared by both writers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usvswarm.export.geodesy import lonlat, moos_local_xy, utm_zone
from usvswarm.export.options import MoosFrame
from usvswarm.export.routes import vehicle_routes
from usvswarm.fileio import write_bytes

# MAVLink: MAV_FRAME_GLOBAL = 0, MAV_FRAME_GLOBAL_RELATIVE_ALT = 3, MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_CMD_NAV_WAYPOINT = 16


def _fmt(v: float, nd: int) -> str:
    return f"{float(v):.{nd}f}"


def wpl_row(seq, current, frame, lat, lon, param2=0.0) -> str:
    cols = [str(seq), str(current), str(frame), str(MAV_CMD_NAV_WAYPOINT),
            "0", _fmt(param2, 3), "0", "0", _fmt(lat, 10), _fmt(lon, 10), "0", "1"]
    return "\t".join(cols)


def write_qgc(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    tracks = run.vehicle_tracks
    files = []
    for vid, route in vehicle_routes(run, opt).items():
        hlon, hlat = lonlat(g, tracks[vid].xy[:1])
        rlon, rlat = lonlat(g, route)
        lines = ["QGC WPL 110", wpl_row(0, 1, MAV_FRAME_GLOBAL, hlat[0], hlon[0])]
        lines += [wpl_row(k, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, b, a, st.accept_m)
                  for k, (a, b) in enumerate(zip(rlon.tolist(), rlat.tolist()), start=1)]
        files.append(write_bytes(out / "missions" / f"vehicle_{vid}.waypoints",
                                 "\n".join(lines) + "\n"))
    return files


def write_moos(run, st, opt, out: Path) -> list[Path]:
    g = run.georef
    lat0, lon0 = g.lat0_deg, g.lon0_deg
    slip = opt.moos_slip_radius_m if opt.moos_slip_radius_m is not None else 3.0 * st.accept_m
    files = []
    frame_note = {
        MoosFrame.UTM: "MOOS local UTM (CMOOSGeodesy::LatLong2LocalUTM, zone "
                       f"{utm_zone(lat0, lon0)}) about LatOrigin/LongOrigin",
        MoosFrame.MAP: "map metres minus the georef centre (flat approximation)",
    }[opt.moos_frame]
    for vid, route in vehicle_routes(run, opt).items():
        if opt.moos_frame is MoosFrame.UTM:
            lon, lat = lonlat(g, route)
            x, y = moos_local_xy(lon, lat, lat0, lon0)
        else:
            x, y = route[:, 0] - g.x0_m, route[:, 1] - g.y0_m
        x, y = np.atleast_1d(x), np.atleast_1d(y)
        pts = ":".join(f"{a:.3f},{b:.3f}" for a, b in zip(x.tolist(), y.tolist()))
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
