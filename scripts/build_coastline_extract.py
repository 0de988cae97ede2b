"""Build the shipped Portsmouth Harbour coastline extract (run once; needs roaring-landmask).

Loads the OpenStreetMap land polygons carried by roaring-landmask (LandmaskProvider.Osm,
about 10 s and 1 GB), clips them to a lon/lat box a margin beyond the 2880 m map square,
and writes into src/usvswarm/data/:

* ``portsmouth_osm.wkb``  - the clipped land polygons (WGS84 lon/lat, one WKB geometry);
* ``portsmouth_osm.json`` - the map definition (centre, shape, resolution) and provenance
  (source, licence, extraction date, roaring-landmask version, checksum).

Usage: python scripts/build_coastline_extract.py [--check-png /tmp/portsmouth_check.png]
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import shapely

from usvswarm.maps import coastline
from usvswarm.maps.grid import GeoReference

# Map definition. Centre chosen so that the harbour entrance (Fort Blockhouse - Round Tower,
# ~50.7900 N 1.1105 W), the approach channel towards Spithead (S/SE) and the inner channel
# (N) are all inside the square; see the check PNG.
CENTRE_LAT_DEG = 50.7905
CENTRE_LON_DEG = -1.1060
SHAPE = (800, 800)  # rows, cols (paper: 800 x 800 px)
RESOLUTION_M = 3.6  # paper: 1 px = 3.6 m
MARGIN_DEG = 0.01  # clip box margin beyond the map square (~0.7 km E-W, 1.1 km N-S)
# Suggested route for the `portsmouth` scenario, image pixels (col, row), row 0 = north;
# both >= 72 m from land and connected by water with 72 m clearance (checked below).
START_PX = (380, 720)
GOAL_PX = (230, 80)
SAFETY_M = 72.0

DATA = Path(__file__).resolve().parents[1] / "src" / "usvswarm" / "data"


def _atomic_write(path: Path, payload: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def check_route(land: np.ndarray, res: float, start_px, goal_px, safety_m: float) -> dict:
    """Clearance of start/goal and 8-connectivity of water with >= safety_m clearance."""
    from scipy import ndimage

    clear = ndimage.distance_transform_edt(~land) * res
    ok = clear >= safety_m
    lab, _ = ndimage.label(ok, structure=np.ones((3, 3), bool))
    (sc, sr), (gc, gr) = start_px, goal_px
    connected = bool(lab[sr, sc] != 0 and lab[sr, sc] == lab[gr, gc])
    # bottleneck: largest clearance t such that start and goal stay connected (entrance/2)
    lo, hi = 0.0, float(min(clear[sr, sc], clear[gr, gc]))
    while hi - lo > 0.25:
        mid = 0.5 * (lo + hi)
        lab_m, _ = ndimage.label(clear >= mid, structure=np.ones((3, 3), bool))
        if lab_m[sr, sc] != 0 and lab_m[sr, sc] == lab_m[gr, gc]:
            lo = mid
        else:
            hi = mid
    return {
        "start_clearance_m": float(clear[sr, sc]),
        "goal_clearance_m": float(clear[gr, gc]),
        "connected_at_safety": connected,
        "bottleneck_clearance_m": lo,
        "bottleneck_width_m": 2 * lo + res,
    }


def render_png(land: np.ndarray, path: str, marks: dict, res: float, safety_m: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import ndimage

    clear = ndimage.distance_transform_edt(~land) * res
    fig, ax = plt.subplots(figsize=(9, 9))
    ax.imshow(land, cmap="gray_r", interpolation="nearest")
    ax.contour(clear >= safety_m, [0.5], colors="tab:blue", linewidths=0.6)
    for label, (c, r) in marks.items():
        ax.plot(c, r, "r+", ms=14)
        ax.annotate(label, (c, r), color="red", xytext=(6, 6), textcoords="offset points")
    ax.set_title(f"Portsmouth {land.shape[1]}x{land.shape[0]} @ {res} m; blue: {safety_m} m")
    ax.set_xticks(range(0, land.shape[1] + 1, 100))
    ax.set_yticks(range(0, land.shape[0] + 1, 100))
    ax.grid(True, alpha=0.3)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check-png", default="/tmp/portsmouth_check.png")
    ap.add_argument("--out", type=Path, default=DATA)
    args = ap.parse_args(argv)

    h, w = SHAPE
    georef = GeoReference(CENTRE_LAT_DEG, CENTRE_LON_DEG, w * RESOLUTION_M / 2, h * RESOLUTION_M / 2)
    lon_min, lat_min, lon_max, lat_max = coastline.grid_lonlat_bounds(georef, SHAPE, RESOLUTION_M)
    clip = (
        round(lon_min - MARGIN_DEG, 4), round(lat_min - MARGIN_DEG, 4),
        round(lon_max + MARGIN_DEG, 4), round(lat_max + MARGIN_DEG, 4),
    )
    print(f"map bbox {lon_min:.5f} {lat_min:.5f} {lon_max:.5f} {lat_max:.5f}; clip {clip}")
    polys = coastline.osm_land_polygons(*clip)
    geom = shapely.MultiPolygon(list(polys))
    wkb = shapely.to_wkb(geom, output_dimension=2)
    land = coastline.rasterize_lonlat_polygons(polys, georef, SHAPE, RESOLUTION_M)
    route = check_route(land, RESOLUTION_M, START_PX, GOAL_PX, SAFETY_M)
    print(json.dumps(route, indent=1))
    if not route["connected_at_safety"]:
        print("start and goal are not connected at the safety distance", file=sys.stderr)
        return 1

    ex, ey = georef.lonlat_to_xy(-1.1105, 50.7900)
    meta = {
        "name": "portsmouth",
        "description": "Portsmouth Harbour entrance, approach and inner channel (UK)",
        "centre_lat_deg": CENTRE_LAT_DEG,
        "centre_lon_deg": CENTRE_LON_DEG,
        "shape": list(SHAPE),
        "resolution_m": RESOLUTION_M,
        "projection": "local transverse Mercator (WGS84) centred on the map, "
        "x_0/y_0 = half the map size (projected coordinates = map-frame metres)",
        "map_bbox_lonlat": [round(v, 6) for v in (lon_min, lat_min, lon_max, lat_max)],
        "clip_bbox_lonlat": list(clip),
        "raster_rule": "cell is land iff its centre lies inside a land polygon",
        "source": "OpenStreetMap land polygons via roaring-landmask (LandmaskProvider.Osm)",
        "roaring_landmask_version": coastline.roaring_landmask_version(),
        "licence": "ODbL-1.0 (Open Database License)",
        "attribution": coastline.OSM_ATTRIBUTION,
        "extracted_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "polygons": int(len(polys)),
        "vertices": int(shapely.get_num_coordinates(geom)),
        "wkb_file": coastline.PORTSMOUTH_WKB,
        "wkb_sha256": hashlib.sha256(wkb).hexdigest(),
        "land_fraction": round(float(land.mean()), 6),
        "entrance_px": [int(ex // RESOLUTION_M), int(SHAPE[0] - 1 - ey // RESOLUTION_M)],
        "suggested_route": {
            "start_px": list(START_PX),
            "goal_px": list(GOAL_PX),
            "safety_m": SAFETY_M,
            **{k: (round(v, 2) if isinstance(v, float) else v) for k, v in route.items()},
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    _atomic_write(args.out / coastline.PORTSMOUTH_WKB, wkb)
    _atomic_write(
        args.out / coastline.PORTSMOUTH_META,
        (json.dumps(meta, indent=2, ensure_ascii=False) + "\n").encode("utf-8"),
    )
    print(f"wrote {args.out / coastline.PORTSMOUTH_WKB} ({len(wkb)} B), {len(polys)} polygons")
    if args.check_png:
        marks = {"start": START_PX, "goal": GOAL_PX, "entrance": tuple(meta["entrance_px"])}
        render_png(land, args.check_png, marks, RESOLUTION_M, SAFETY_M)
        print(f"check image {args.check_png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
