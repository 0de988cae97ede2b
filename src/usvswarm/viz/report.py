"""A self-contained HTML report of one run: metrics table, scenario, embedded figures.

The page has no external assets: PNGs are embedded as base64 ``data:`` URIs and the CSS is
inline, so ``report.html`` can be mailed or archived alone.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError
from usvswarm.fileio import atomic_target

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: Units implied by the name suffix of a metric (STYLE: units live in the names).
_UNIT_SUFFIXES = (
    ("_radps", "rad/s"),
    ("_degps", "deg/s"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_1pm", "1/m"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_pct", "%"),
    ("_km", "km"),
    ("_m2", "m²"),
    ("_m", "m"),
    ("_s", "s"),
    ("_hz", "Hz"),
)

#: Default captions of the figures written by :func:`usvswarm.viz.figures.make_run_figures`.
CAPTIONS = {
    "plan": "Offline layer: constrained A* cell path, safety zone, waypoints and smoothed "
    "path (cf. paper Fig. 10).",
    "tracks": "Vehicle tracks, reference path, barycentre track and formations at the start, "
    "middle and end of the run (cf. paper Figs. 12 and 15).",
    "speed_refs": "Reference speed of each vehicle with the [0.2, 1.5] m/s bounds "
    "(cf. paper Figs. 13 and 16).",
    "tracking": "Actual (blue) vs reference (red) surge speed and heading "
    "(cf. paper Figs. 14 and 17).",
    "separation": "Minimum pairwise separation over time with 2 eta and the collision "
    "distance.",
    "shore_clearance": "Distance of each vehicle to the nearest land cell over time; the "
    "shore term acts within 5 eta.",
    "cross_track": "Barycentre cross-track (nu) and along-track (rho) errors in the "
    "virtual target's Serret-Frenet frame (Eq. 8).",
    "animation": "Animation of the run.",
}

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:2em auto;
max-width:1100px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;border-bottom:1px solid #ccc;
padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .6em;
text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
th{background:#f0f3f6}tr:nth-child(even) td{background:#fafafa}
pre{background:#f6f8fa;border:1px solid #ddd;padding:.8em;overflow:auto;font-size:.85em}
figure{margin:1.2em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444;margin-top:.3em}
.meta{color:#666;font-size:.85em}
h3{font-size:1em;margin:1.2em 0 .4em}.replay{font-size:1.05em;background:#eef5fb;
border:1px solid #bcd;padding:.5em .8em;border-radius:4px}
"""


def usvswarm_version() -> str:
    """The installed usvswarm version, else the source tree's ``usvswarm.__version__``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("usvswarm")
    except PackageNotFoundError:
        from usvswarm import __version__

        return __version__


def unit_for(key: str) -> str:
    """Unit implied by a metric name's suffix (``min_separation_m`` -> ``m``), else ''."""
    k = key.lower()
    for suffix, unit in _UNIT_SUFFIXES:
        if k.endswith(suffix):
            return unit
    return ""


def flatten_metrics(metrics: Mapping, prefix: str = "") -> list[tuple[str, object]]:
    """Nested dicts -> [(dotted.key, value)] in insertion order."""
    rows: list[tuple[str, object]] = []
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            rows.extend(flatten_metrics(v, key + "."))
        else:
            rows.append((key, v))
    return rows


def format_value(v) -> tuple[str, bool]:
    """Display text of a metric value and whether it is numeric (right-aligned)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool):
        return ("yes" if v else "no"), False
    if isinstance(v, int):
        return f"{v:d}", True
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN", True
        if math.isinf(v):
            return ("∞" if v > 0 else "-∞"), True
        return f"{v:.4g}", True
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        items = [format_value(x)[0] for x in v[:8]]
        more = f", … ({len(v)} values)" if len(v) > 8 else ""
        return "[" + ", ".join(items) + more + "]", False
    if v is None:
        return "—", False
    return str(v), False


def _is_records(v) -> bool:
    """A non-empty list of dicts (e.g. ``per_vehicle``): shown as its own table."""
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def _cell_text(v) -> tuple[str, bool]:
    if isinstance(v, Mapping):
        return "; ".join(f"{k}: {format_value(x)[0]}" for k, x in v.items()), False
    if _is_records(v):
        return " | ".join(_cell_text(x)[0] for x in v), False
    return format_value(v)


def _metrics_table(metrics: Mapping) -> str:
    rows = flatten_metrics(metrics)
    if not rows:
        return "<p>No metrics.</p>"
    out = ["<table>", "<tr><th>metric</th><th>value</th><th>unit</th></tr>"]
    for key, v in rows:
        if _is_records(v):
            out.append(f'<tr><td>{html.escape(key)}</td><td><a href="#table-{html.escape(key)}">'
                       f"table of {len(v)} rows below</a></td><td></td></tr>")
            continue
        text, numeric = format_value(v)
        cls = ' class="num"' if numeric else ""
        out.append(
            f"<tr><td>{html.escape(key)}</td><td{cls}>{html.escape(text)}</td>"
            f"<td>{html.escape(unit_for(key.rsplit('.', 1)[-1]))}</td></tr>"
        )
    out.append("</table>")
    for key, v in rows:
        if _is_records(v):
            out.append(records_table(key, v))
    return "\n".join(out)


def records_table(name: str, records) -> str:
    """A list of dicts (``per_vehicle``) as an HTML table: one column per key, units in the
    header from each key's suffix; long tables fold into a ``<details>``."""
    esc = html.escape
    cols: list[str] = []
    for r in records:
        cols.extend(k for k in r if k not in cols)
    head = "".join(
        f"<th>{esc(str(c))}" + (f" ({esc(unit_for(str(c)))})" if unit_for(str(c)) else "") + "</th>"
        for c in cols)
    body = []
    for r in records:
        cells = []
        for c in cols:
            text, numeric = _cell_text(r.get(c))
            cls = ' class="num"' if numeric else ""
            cells.append(f"<td{cls}>{esc(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    table = (f'<table id="table-{esc(name)}" class="records"><tr>{head}</tr>'
             + "\n".join(body) + "</table>")
    title = f"<h3>{esc(name)} ({len(records)} rows)</h3>"
    if len(records) > 20:
        return f"{title}<details><summary>show the table</summary>{table}</details>"
    return title + table


def png_data_uri(path: Path) -> str:
    """A PNG file as a ``data:`` URI (self-contained HTML); ExportError if it is not a PNG."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ExportError(f"cannot read figure {str(path)!r}: {exc}") from exc
    if not data.startswith(PNG_MAGIC):
        raise ExportError(f"figure {str(path)!r} is not a PNG file")
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _gif_data_uri(path: Path) -> str:
    data = Path(path).read_bytes()
    if data[:6] not in (b"GIF87a", b"GIF89a"):
        raise ExportError(f"animation {str(path)!r} is not a GIF file")
    return "data:image/gif;base64," + base64.b64encode(data).decode("ascii")


def render_report(figures: Mapping[str, Path], metrics: Mapping, scenario_toml: str,
                  title: str, attribution: str = "", captions: Mapping[str, str] | None = None,
                  replay: str | None = None) -> str:
    """The report page as a string (see :func:`write_report`)."""
    caps = dict(CAPTIONS)
    caps.update(captions or {})
    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{esc(title)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>{esc(title)}</h1>",
        f'<p class="meta">Generated by usvswarm {esc(usvswarm_version())}: double-layered '
        "USV swarm guidance after Singh et al. (2020), J. Mar. Sci. Eng. 8(9), 624.</p>",
    ]
    if replay:
        parts.append(f'<p class="replay"><a href="{esc(replay)}">Interactive replay of the run'
                     f"</a> ({esc(replay)}: map, vehicles, neighbour links, time slider; opens "
                     "offline in any browser)</p>")
    parts += [
        "<h2>Metrics</h2>",
        _metrics_table(metrics),
        "<h2>Figures</h2>",
    ]
    if not figures:
        parts.append("<p>No figures.</p>")
    for name, path in figures.items():
        path = Path(path)
        uri = _gif_data_uri(path) if path.suffix.lower() == ".gif" else png_data_uri(path)
        cap = caps.get(name, name.replace("_", " "))
        parts.append(
            f'<figure id="fig-{esc(name)}"><img src="{uri}" alt="{esc(name)}">'
            f"<figcaption><b>{esc(name)}</b>: {esc(cap)}</figcaption></figure>"
        )
    parts += ["<h2>Scenario</h2>", f"<pre>{esc(scenario_toml or '')}</pre>"]
    if attribution:
        parts.append(f'<p class="meta">Map data: {esc(attribution)}</p>')
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def write_report(run_dir, figures: Mapping[str, Path], metrics: Mapping, scenario_toml: str,
                 title: str = "usvswarm run", *, attribution: str | None = None,
                 captions: Mapping[str, str] | None = None) -> Path:
    """Write ``run_dir/report.html``: one self-contained page, written atomically.

    Metrics become a table (units from the ``_m``/``_s``/``_mps``... suffix of each name,
    nested dicts flattened to dotted keys), the scenario TOML goes in a ``<pre>``, figures
    (PNG; GIF for an animation) are embedded as base64 data URIs with captions. The map
    attribution is ``attribution`` or, when that is None, ``metrics["attribution"]`` /
    ``metrics["map"]["attribution"]`` if present. A list of dicts (``per_vehicle``) becomes
    a table of its own. When ``run_dir/replay.html`` exists the page links to it. All text is
    HTML-escaped.
    """
    if attribution is None:
        attribution = str(metrics.get("attribution", "") or "")
        m = metrics.get("map")
        if not attribution and isinstance(m, Mapping):
            attribution = str(m.get("attribution", "") or "")
    replay = "replay.html" if (Path(run_dir) / "replay.html").is_file() else None
    page = render_report(figures, metrics, scenario_toml, title, attribution, captions, replay)
    out = Path(run_dir) / "report.html"
    with atomic_target(out) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return out
