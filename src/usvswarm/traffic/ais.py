"""AIS replay: ships from an NMEA AIVDM/AIVDO log, decoded with ``pyais``.

Messages used: types 1, 2, 3 (class A) and 18 (class B) for position, course over ground,
speed over ground and heading; 5 (class A static data) and 24 (class B static data, parts
A and B) for the name and the dimensions (length = to_bow + to_stern, beam = to_port +
to_starboard). Multi-sentence messages (type 5) are reassembled by sequence id and channel.

Time of a sentence, in this order:

1. an NMEA 4.10 tag block ``\\c:<unix time>*hh\\`` in front of the sentence (seconds; a
   value above 1e11 is taken as milliseconds);
2. else a receiver timestamp prefix: the text before the ``!`` of the sentence, if it is a
   number (UNIX seconds) or an ISO 8601 date-time (``2024-05-01T12:00:00Z``, naive = UTC);
3. else the sentence has no time and is skipped (counted with the malformed ones).

A multi-sentence message takes the time of its first sentence. Simulation time 0 is the
earliest time of a decoded position report. Between two reports of a ship its position is
interpolated linearly in map metres, its course (the reported COG, else the direction
between the reports) and speed (the reported SOG, else distance over time) too; before its
first and after its last report the ship is absent (NaN). Reports without a valid position
(lon 181, lat 91) are ignored. Sentences that fail to parse or decode, and untimed ones,
are skipped and counted in ONE warning line on stderr; a log with no decodable position
report is a :class:`~usvswarm.errors.ScenarioError` (the CLI's one-line exit 2). Ships of
unknown size get ``DEFAULT_LENGTH_M`` x ``DEFAULT_BEAM_M``.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from usvswarm.errors import ScenarioError

POSITION_TYPES = (1, 2, 3, 18)
KNOT_MPS = 1852.0 / 3600.0
DEFAULT_LENGTH_M = 20.0
DEFAULT_BEAM_M = 5.0
_TAG = re.compile(r"\\([^\\]*)\\")


def _tag_time(line: str):
    """UNIX time from the ``c:`` field of a tag block, and the rest of the line."""
    m = _TAG.search(line)
    t = None
    if m:
        body = m.group(1).split("*")[0]
        for field in body.split(","):
            if field.startswith("c:"):
                try:
                    t = float(field[2:])
                except ValueError:
                    t = None
        line = line[:m.start()] + line[m.end():]
    if t is not None and t > 1e11:
        t /= 1000.0
    return t, line


def _prefix_time(prefix: str):
    p = prefix.strip().rstrip(",;").strip()
    if not p:
        return None
    try:
        return float(p)
    except ValueError:
        pass
    try:
        dt = datetime.fromisoformat(p.replace("Z", "+00:00"))
    except ValueError:
        return None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=UTC)
    return dt.timestamp()


def parse_log(text: str):
    """(list of (time_s, decoded message), sentences, skipped) from the log's text."""
    import pyais

    out = []
    pending: dict = {}
    n_sent = 0
    skipped = 0
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        n_sent += 1
        t, rest = _tag_time(line)
        i = rest.find("!")
        if i < 0:
            skipped += 1
            continue
        if t is None:
            t = _prefix_time(rest[:i])
        sentence = rest[i:].strip()
        f = sentence.split(",")
        if len(f) < 7 or f[0][3:6] not in ("VDM", "VDO"):
            skipped += 1
            continue
        try:
            count, index = int(f[1]), int(f[2])
        except ValueError:
            skipped += 1
            continue
        if count > 1:
            key = (f[3], f[4])
            if index == 1:
                if key in pending:
                    skipped += len(pending[key][1])
                pending[key] = (t, [sentence])
                continue
            if key not in pending:
                skipped += 1
                continue
            t0, parts = pending[key]
            parts.append(sentence)
            if len(parts) < count:
                continue
            del pending[key]
            t, sentences = t0, parts
        else:
            sentences = [sentence]
        if t is None:
            skipped += len(sentences)
            continue
        try:
            msg = pyais.decode(*[s.encode() for s in sentences])
        except Exception:  # noqa: BLE001 - pyais raises many types on bad input
            skipped += len(sentences)
            continue
        out.append((float(t), msg))
    skipped += sum(len(p[1]) for p in pending.values())
    return out, n_sent, skipped


@dataclass(frozen=True)
class AisShip:
    """A ship replayed from AIS reports (``t_s`` relative to the log's start)."""

    name: str
    length_m: float
    beam_m: float
    t_s: np.ndarray
    xy: np.ndarray
    course_rad: np.ndarray
    speed_mps: np.ndarray
    planned: bool = False  # its future is not known to the swarm (straight-line predictions)

    def states(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        out = np.full((t.size, 4), np.nan)
        inside = (t >= self.t_s[0]) & (t <= self.t_s[-1])
        if not inside.any():
            return out
        ti = t[inside]
        out[inside, 0] = np.interp(ti, self.t_s, self.xy[:, 0])
        out[inside, 1] = np.interp(ti, self.t_s, self.xy[:, 1])
        c = np.interp(ti, self.t_s, np.unwrap(self.course_rad))
        out[inside, 2] = np.arctan2(np.sin(c), np.cos(c))
        out[inside, 3] = np.interp(ti, self.t_s, self.speed_mps)
        return out


def _ships_from(messages, grid):
    reports: dict = {}
    static: dict = {}
    for t, m in messages:
        typ = int(getattr(m, "msg_type", 0))
        mmsi = int(getattr(m, "mmsi", 0))
        if typ in POSITION_TYPES:
            lon, lat = getattr(m, "lon", None), getattr(m, "lat", None)
            if lon is None or lat is None or abs(lon) > 180 or abs(lat) > 90:
                continue
            sog = getattr(m, "speed", None)
            cog = getattr(m, "course", None)
            sog = float(sog) * KNOT_MPS if sog is not None and sog < 102.25 else np.nan
            cog = float(cog) if cog is not None and cog < 360 else np.nan
            reports.setdefault(mmsi, []).append((t, float(lon), float(lat), cog, sog))
        elif typ in (5, 24):
            st = static.setdefault(mmsi, {})
            name = (getattr(m, "shipname", None) or "").strip(" @")
            if name:
                st["name"] = name
            bow = getattr(m, "to_bow", None)
            if bow is not None:
                length = float(bow) + float(getattr(m, "to_stern", 0) or 0)
                beam = float(getattr(m, "to_port", 0) or 0) + float(getattr(m, "to_starboard", 0) or 0)
                if length > 0:
                    st["length"] = length
                if beam > 0:
                    st["beam"] = beam
    return reports, static


def load_ais(path, grid):
    """(list of :class:`AisShip`, skipped sentence count) from an NMEA log file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ScenarioError(f"traffic.ais: {p}: cannot read ({exc.strerror or exc})") from None
    if grid.georef is None:
        raise ScenarioError(f"traffic.ais: {p}: the map has no georeference to place AIS "
                            "positions (lon/lat)")
    messages, n_sent, skipped = parse_log(text)
    reports, static = _ships_from(messages, grid)
    if not reports:
        raise ScenarioError(f"traffic.ais: {p}: no decodable AIS position report (types 1, 2, 3, "
                            f"18 with a time) in {n_sent} sentences")
    t0 = min(r[0] for rs in reports.values() for r in rs)
    ships = []
    for mmsi in sorted(reports):
        r = np.array(sorted(reports[mmsi]), float)
        _, first = np.unique(r[:, 0], return_index=True)  # one report per instant
        r = r[first]
        x, y = grid.lonlat_to_xy(r[:, 1], r[:, 2])
        xy = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
        t = r[:, 0] - t0
        d = np.diff(xy, axis=0)
        dt = np.diff(t)
        seg_c = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
        seg_v = np.hypot(d[:, 0], d[:, 1]) / np.where(dt > 0, dt, 1.0) if len(d) else np.zeros(0)
        fill_c = np.concatenate([seg_c, seg_c[-1:]]) if len(d) else np.zeros(1)
        fill_v = np.concatenate([seg_v, seg_v[-1:]]) if len(d) else np.zeros(1)
        course = np.where(np.isfinite(r[:, 3]), np.radians(90.0 - r[:, 3]), fill_c)
        speed = np.where(np.isfinite(r[:, 4]), r[:, 4], fill_v)
        st = static.get(mmsi, {})
        ships.append(AisShip(st.get("name", f"mmsi-{mmsi}"), st.get("length", DEFAULT_LENGTH_M),
                             st.get("beam", DEFAULT_BEAM_M), t, xy, course, speed))
    return ships, skipped


def load_ais_traffic(path, grid) -> list:
    """:func:`load_ais` with the one warning line for skipped sentences."""
    ships, skipped = load_ais(path, grid)
    if skipped:
        sys.stderr.write(f"usvswarm: warning: {path}: skipped {skipped} malformed or untimed AIS "
                         f"sentence{'s' if skipped != 1 else ''}\n")
    return ships

