"""``replay.html``: an interactive, self-contained replay of one run folder in the browser.

:func:`usvswarm.outputs.write_replay` reads what a run folder holds (``trajectories.csv``, ``path.csv``,
``plan.json``, ``map.npy``, ``scenario.toml``, ``metrics.json`` and, from the traffic
layer, ``ships.csv``; see docs/INTERFACES.md "run folder") and writes one HTML file that
works from disk with no network: the map is an embedded PNG, the JavaScript and CSS are
inline (template ``replay_template.html`` next to this module), and the recorded data is
packed as base64 typed arrays (Float32 positions, Uint16 headings, Uint8 speeds, bit-packed
``active`` flags), decimated in time to a size budget (:func:`replay_data`). The page draws
on a canvas (map, reference path, vehicles with short trails, barycentre, virtual target,
neighbour links within ``visibility_m``, lost vehicles, ships with their domains) and plots
the minimum separation and the shore distance over time in a strip under the map.

Reading the folder is :mod:`usvswarm.viz.replay_run`; the series of the strip are
:mod:`usvswarm.viz.replay_series`. A ship without a size in ``scenario.toml`` is drawn as a
marker with no domain.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError
from usvswarm.fileio import write_text
from usvswarm.viz.replay_run import RunRecord
from usvswarm.viz.replay_series import envelope_min, frame_indices

#: Instants kept at most (a slider cannot address more) and instants x vehicles at most
#: (about 11 bytes each, 15 after base64: at most ~24 MB, under the 30 MB page budget).
MAX_FRAMES = 4000
MAX_VEHICLE_SAMPLES = 1_600_000
#: Points of the time strip (screen columns) and of the reference path polyline.
STRIP_POINTS = 2000
PATH_POINTS = 4000
#: Largest side of the embedded map image, pixels (bigger masks are box-downsampled).
MAP_MAX_PX = 4096
#: Ship domain: the Fujii & Tanaka (1971) ellipse for harbours and narrow channels,
#: 6 L x 1.6 L (full axes along x across the ship's course), centred on the ship.
DOMAIN_ALONG_L = 3.0
DOMAIN_ACROSS_L = 0.8

LAND_RGB = (216, 200, 160)
WATER_RGB = (214, 234, 248)

_TEMPLATE = "replay_template.html"
_DATA_MARK = "/*__USVSWARM_REPLAY_DATA__*/null"


# --------------------------------------------------------------------------------------
# packing
def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _f32(a) -> str:
    return _b64(np.asarray(a, dtype="<f4"))


def map_png_uri(land: np.ndarray, max_px: int = MAP_MAX_PX) -> tuple[str, tuple[int, int]]:
    """The land mask as a 2-colour PNG ``data:`` URI (row 0 north) and its (width, height)."""
    from PIL import Image

    img = Image.fromarray(np.where(land, 255, 0).astype(np.uint8), mode="L")
    if max(img.size) > max_px:
        f = max_px / max(img.size)
        size = (max(1, round(img.width * f)), max(1, round(img.height * f)))
        img = img.resize(size, Image.Resampling.BOX)
    pal = Image.fromarray((np.asarray(img) >= 128).astype(np.uint8), mode="P")
    pal.putpalette(list(WATER_RGB) + list(LAND_RGB))
    buf = io.BytesIO()
    pal.save(buf, format="PNG", optimize=True, bits=1)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii"), img.size


def _interp_nan(t_new, t, v):
    """np.interp, NaN outside the recorded span [t[0], t[-1]] (a ship not yet / no longer there)."""
    out = np.interp(t_new, t, v)
    out[(t_new < t[0] - 1e-9) | (t_new > t[-1] + 1e-9)] = np.nan
    return out


def _section(scenario: dict, name: str) -> dict:
    s = scenario.get(name)
    return s if isinstance(s, dict) else {}


def _positive_or(v, default: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        return default
    return float(v)


def replay_data(run: RunRecord, vt_s: np.ndarray | None = None, *,
                strip: tuple | None = None, max_frames: int = MAX_FRAMES,
                max_vehicle_samples: int = MAX_VEHICLE_SAMPLES) -> dict:
    """The page's data: JSON-ready dict of scalars and base64 typed arrays.

    ``vt_s`` (T,) virtual-target arc length per recorded instant (m), when known.
    ``strip``: (min separation (T,), min shore distance (T,) or None) per recorded instant,
    from :mod:`usvswarm.metrics` (``min_separation_per_instant``,
    ``min_shore_distance_per_instant``); None: the page has no strip series.
    Vehicles' headings are packed as Uint16 (2 pi / 65536 rad steps), speed magnitudes as
    Uint8 (``speed_scale`` m/s steps, 255 = unknown), ``active`` one bit per sample.
    """
    T, N = run.positions.shape[:2]
    idx = frame_indices(T, N, max_frames=max_frames, max_vehicle_samples=max_vehicle_samples)
    t = run.t[idx]
    pos = run.positions[idx]
    act = run.active[idx]
    head = np.mod(run.headings[idx], 2 * np.pi)
    hq = np.where(np.isfinite(head), np.round(head / (2 * np.pi) * 65536.0) % 65536, 0)
    sp = run.speeds[idx]
    finite_sp = np.isfinite(sp)
    smax = float(np.nanmax(np.abs(sp))) if finite_sp.any() else 0.0
    scale = smax / 254.0 if smax > 0 else 1.0
    sq = np.where(finite_sp, np.clip(np.round(np.abs(sp) / scale), 0, 254), 255)

    # barycentre of active vehicles (as SimResult.centroid), NaN when none is active
    w = (act & np.isfinite(pos).all(axis=2)).astype(float)
    cnt = w.sum(axis=1)
    cen = np.einsum("tn,tnk->tk", w, np.nan_to_num(pos)) / np.where(cnt > 0, cnt, 1)[:, None]
    cen[cnt == 0] = np.nan

    swarm = _section(run.scenario, "swarm")
    outputs = _section(run.scenario, "outputs")
    eta = _positive_or(swarm.get("eta_m"), 3.0)
    data: dict = {
        "version": 1,
        "title": f"usvswarm replay: {run.scenario.get('name') or run.run_dir.name}",
        "n": int(N),
        "frames": len(idx),
        "recorded": int(T),
        "ids": run.ids.astype(int).tolist(),
        "t": _f32(t),
        "xy": _f32(pos.reshape(-1)),
        "heading": _b64(hq.astype("<u2").reshape(-1)) if np.isfinite(head).any() else None,
        "speed": _b64(sq.astype(np.uint8).reshape(-1)),
        "speed_scale": scale,
        "active": _b64(np.packbits(act.reshape(-1), bitorder="little")),
        "centroid": _f32(cen.reshape(-1)),
        "visibility_m": _positive_or(swarm.get("visibility_m"), 60.0),
        "eta_m": eta,
        "near_miss_m": 2.0 * eta,
        "collision_m": _positive_or(outputs.get("collision_m"),
                                    _positive_or(run.metrics.get("collision_threshold_m"), 2.0)),
        "map": None,
        "path": None,
        "vt": None,
        "vt_s": None,
        "ships": [],
    }
    bounds = [pos[..., 0], pos[..., 1]]
    if run.path_xy is not None:
        k = np.unique(np.linspace(0, len(run.path_xy) - 1, min(PATH_POINTS, len(run.path_xy)))
                      .round().astype(int))
        data["path"] = _f32(run.path_xy[k].reshape(-1))
        bounds = [np.append(bounds[0], run.path_xy[:, 0]), np.append(bounds[1], run.path_xy[:, 1])]
    if vt_s is not None and run.path_xy is not None and len(vt_s) == T:
        vs = np.asarray(vt_s, float)
        s = run.path_s
        vx = np.interp(vs[idx], s, run.path_xy[:, 0])
        vy = np.interp(vs[idx], s, run.path_xy[:, 1])
        data["vt"] = _f32(np.column_stack([vx, vy]).reshape(-1))
        data["vt_s"] = {"t": _b64(np.asarray(run.t, "<f8")), "s": _b64(vs.astype("<f8"))}
    grid = None
    m = run.plan.get("map") if isinstance(run.plan.get("map"), dict) else {}
    attribution = str(m.get("attribution") or "")
    if run.land is not None:
        from usvswarm.maps.grid import GridMap

        grid = GridMap(run.land, run.resolution_m, name=str(m.get("name") or "map"),
                       attribution=attribution)
        uri, (w_px, h_px) = map_png_uri(run.land)
        x0, x1, y0, y1 = grid.extent_m
        data["map"] = {"png": uri, "extent": [x0, x1, y0, y1], "name": grid.name,
                       "width_px": w_px, "height_px": h_px, "has_land": bool(run.land.any())}
    data["attribution"] = attribution
    fin = [b[np.isfinite(b)] for b in bounds]
    if fin[0].size and fin[1].size:
        data["bounds"] = [float(fin[0].min()), float(fin[0].max()),
                          float(fin[1].min()), float(fin[1].max())]
    elif data["map"] is not None:
        data["bounds"] = data["map"]["extent"]
    else:
        data["bounds"] = [0.0, 1.0, 0.0, 1.0]
    data["strip"] = _strip(run, strip)
    data["ships"], ship_blobs = _ships(run, t)
    data.update(ship_blobs)
    dt_rec = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    data["trail_frames"] = int(np.clip(round(60.0 / max(dt_rec, 1e-6)), 2, 12 if N > 200 else 120))
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    data["default_speed"] = _nice_speed(duration / 60.0)
    data["summary"] = _summary(run, N, duration)
    return data


def _summary(run: RunRecord, n: int, duration_s: float) -> str:
    """One line under the title: size, duration and the run's headline metrics."""
    m = run.metrics
    parts = [f"{n} USV{'s' if n != 1 else ''}", f"{duration_s:.0f} s"]
    if isinstance(m.get("arrived"), bool):
        parts.append("arrived" if m["arrived"] else "not arrived")
    for key, label in (("min_separation_m", "min separation"),
                       ("min_shore_distance_m", "min shore distance")):
        v = m.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            parts.append(f"{label} {v:.2f} m")
    for key in ("collisions", "near_misses", "groundings"):
        v = m.get(key)
        if isinstance(v, int) and not isinstance(v, bool):
            parts.append(f"{key.replace('_', ' ')} {v}")
    return " · ".join(parts)


def _nice_speed(x: float) -> float:
    """Playback speed (sim seconds per second) that plays the run in about a minute."""
    for v in (1, 2, 5, 10, 20, 50, 100, 200, 500):
        if x <= v:
            return float(v)
    return 1000.0


def _strip(run: RunRecord, series) -> dict:
    """The strip's series reduced to screen columns, keeping every minimum."""
    sep, shore = series if series is not None else (np.full(len(run.t), np.nan), None)
    ts, sep_b = envelope_min(run.t, sep, STRIP_POINTS)
    strip = {"t": _f32(ts), "min_sep": _f32(sep_b), "shore": None, "shore_t": None}
    if shore is not None:
        tsh, sh_b = envelope_min(run.t, shore, STRIP_POINTS)
        strip["shore_t"] = _f32(tsh)
        strip["shore"] = _f32(sh_b)
    return strip


def _ships(run: RunRecord, t: np.ndarray):
    """Ship states resampled at the page's instants: (meta list, {"ship_xy", "ship_course"})."""
    S = len(run.ships)
    if S == 0:
        return [], {"ship_xy": None, "ship_course": None, "ship_speed": None}
    F = len(t)
    xy = np.full((F, S, 2), np.nan)
    course = np.full((F, S), np.nan)
    speed = np.full((F, S), np.nan)
    meta = []
    for k, sh in enumerate(run.ships):  # a loop over ships, each vectorised over time
        st = sh["t"]
        xy[:, k, 0] = _interp_nan(t, st, sh["xy"][:, 0])
        xy[:, k, 1] = _interp_nan(t, st, sh["xy"][:, 1])
        c = sh["course"]
        if np.isfinite(c).all():
            course[:, k] = np.mod(_interp_nan(t, st, np.unwrap(c)), 2 * np.pi)
        if np.isfinite(sh["speed"]).all():
            speed[:, k] = _interp_nan(t, st, sh["speed"])
        L, B = sh["length_m"], sh["beam_m"]
        meta.append({"name": sh["name"], "length_m": L, "beam_m": B,
                     "domain_m": [DOMAIN_ALONG_L * L, DOMAIN_ACROSS_L * L] if L else None})
    return meta, {"ship_xy": _f32(xy.reshape(-1)), "ship_course": _f32(course.reshape(-1)),
                  "ship_speed": _f32(speed.reshape(-1))}


# --------------------------------------------------------------------------------------
# page
def render_replay(data: dict) -> str:
    """The page as a string: the template with ``data`` embedded as JSON."""
    template = resources.files("usvswarm.viz").joinpath(_TEMPLATE).read_text("utf-8")
    if _DATA_MARK not in template:  # pragma: no cover - packaging error
        raise ExportError(f"replay template {_TEMPLATE} has no data mark")
    payload = json.dumps(data, allow_nan=False, separators=(",", ":"), default=_json_default)
    payload = payload.replace("</", "<\\/").replace("<!--", "<\\!--")
    credit = str(data.get("attribution") or "")
    marks = {"__USVSWARM_TITLE__": html.escape(data.get("title", "usvswarm replay")),
             "__USVSWARM_CREDIT_HIDDEN__": "" if credit else " hidden",
             "__USVSWARM_CREDIT__": html.escape(f"Map data {credit}" if credit else "")}
    head, tail = template.split(_DATA_MARK, 1)
    for mark, text in marks.items():  # in the template only, never inside the data
        head = head.replace(mark, text)
    return head + payload + tail


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"cannot serialise {type(o).__name__}")


def _previous_vt(run: RunRecord, page: Path) -> np.ndarray | None:
    """The virtual target's arc length kept in an earlier replay.html of the same run.

    The run folder has no file of its own for ``vt_s``; a page written by the pipeline holds
    it, so ``usvswarm replay`` rewriting that page keeps the virtual target.
    """
    if not page.is_file():
        return None
    try:
        text = page.read_text(encoding="utf-8")
        start = text.index('"vt_s":{"t":"')
        end = text.index("}", start)
        blob = json.loads("{" + text[start:end + 1] + "}")["vt_s"]
        t = np.frombuffer(base64.b64decode(blob["t"]), "<f8")
        s = np.frombuffer(base64.b64decode(blob["s"]), "<f8")
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None
    if len(t) != len(run.t) or len(s) != len(t) or not np.allclose(t, run.t, atol=1e-6):
        return None
    return s.copy()


def _clean_nan(obj):
    """NaN/inf -> None in the JSON scalars (arrays keep NaN inside their bytes)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean_nan(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean_nan(v) for v in obj]
    return obj


def write_replay_page(run: RunRecord, run_dir, vt_s: np.ndarray | None = None,
                      strip: tuple | None = None) -> Path:
    """Write (or rewrite) ``run_dir/replay.html`` for a loaded run folder, atomically.

    ``vt_s`` (T,) the virtual target's arc length per recorded instant (the pipeline passes
    ``SimResult.vt_s``); when None, the one kept in an existing page of the same run is
    reused, else the page shows no virtual target. ``strip``: see :func:`replay_data`.
    The composed entry point is :func:`usvswarm.outputs.write_replay`.
    """
    page = Path(run_dir) / "replay.html"
    if vt_s is None:
        vt_s = _previous_vt(run, page)
    data = _clean_nan(replay_data(run, vt_s, strip=strip))
    return write_text(page, render_replay(data))
