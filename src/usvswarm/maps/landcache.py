"""A local cache of clipped land polygons per lon/lat bbox (``usvswarm map`` of a known place).

Loading every OpenStreetMap land polygon from roaring-landmask takes ~20 s and ~1 GB; the
polygons of one bbox are a few hundred kB. Each call of
:func:`usvswarm.maps.coastline.osm_land_polygons` that had to load them stores its clipped
result here, and a later request for the same bbox, or one inside a cached bbox (clipped
again, same rasterisation rule), is served from disk in milliseconds.

* Where: ``$USVSWARM_CACHE_DIR``, else ``$XDG_CACHE_HOME/usvswarm``, else
  ``~/.cache/usvswarm``; entries in its ``land/`` folder.
* Size bound: ``$USVSWARM_CACHE_MAX_MB`` (default 512 MB); after each write the least
  recently used entries (file mtime, refreshed on every hit) are removed until the folder
  is within the bound. An entry larger than the bound alone is not stored.
* Entry file: one JSON header line (format, version, source and its version, bbox, count,
  payload size and SHA-256) then the WKB of a GeometryCollection of the polygons (binary
  doubles: exact coordinates). Written atomically (temporary file + rename).
* A corrupted, truncated or foreign entry is removed and treated as a miss (rebuilt);
  an unwritable cache folder only means no caching. Entries of another data source version
  are never used (and age out by LRU).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

FORMAT = "usvswarm-land-cache"
VERSION = 1
SUFFIX = ".landcache"
DEFAULT_MAX_MB = 512.0
_MAX_HEADER = 4096  # bytes of the header line


def cache_dir() -> Path:
    """The user's usvswarm cache folder (see module docstring; not created here)."""
    env = os.environ.get("USVSWARM_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "usvswarm"


def max_bytes_from_env() -> int:
    """Size bound in bytes from ``$USVSWARM_CACHE_MAX_MB`` (bad or missing -> default)."""
    raw = os.environ.get("USVSWARM_CACHE_MAX_MB")
    try:
        mb = float(raw) if raw is not None else DEFAULT_MAX_MB
    except ValueError:
        mb = DEFAULT_MAX_MB
    if not (mb >= 0 and mb != float("inf")):
        mb = DEFAULT_MAX_MB
    return int(mb * 1024 * 1024)


def _contains(outer, inner, tol: float = 1e-12) -> bool:
    return (outer[0] <= inner[0] + tol and outer[1] <= inner[1] + tol
            and outer[2] >= inner[2] - tol and outer[3] >= inner[3] - tol)


class LandCache:
    """Clipped polygons per bbox for one data ``source`` (e.g. ``"roaring-landmask 0.9.1"``)."""

    def __init__(self, source: str, root: Path | None = None, max_bytes: int | None = None):
        self.source = str(source)
        self.root = (Path(root) if root is not None else cache_dir()) / "land"
        self.max_bytes = max_bytes_from_env() if max_bytes is None else int(max_bytes)

    # -- naming --------------------------------------------------------------------------
    def _key(self, bbox) -> str:
        text = json.dumps([FORMAT, VERSION, self.source, [float(v) for v in bbox]])
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def path_for(self, bbox) -> Path:
        return self.root / f"{self._key(bbox)}{SUFFIX}"

    def _entries(self) -> list[Path]:
        try:
            return [p for p in self.root.iterdir() if p.name.endswith(SUFFIX)]
        except OSError:
            return []

    # -- reading -------------------------------------------------------------------------
    def _header(self, path: Path) -> dict | None:
        try:
            with open(path, "rb") as fh:
                line = fh.readline(_MAX_HEADER)
            head = json.loads(line)
        except (OSError, ValueError):
            return None
        ok = (isinstance(head, dict) and head.get("format") == FORMAT
              and head.get("version") == VERSION and isinstance(head.get("bbox"), list)
              and len(head["bbox"]) == 4)
        return head if ok else None

    def _load(self, path: Path, head: dict):
        """Polygons of an entry, or None (and the entry removed) if it is corrupted."""
        import shapely

        try:
            data = path.read_bytes()
            nl = data.index(b"\n")
            payload = data[nl + 1:]
            if (len(payload) != head.get("bytes")
                    or hashlib.sha256(payload).hexdigest() != head.get("sha256")):
                raise ValueError("checksum")
            parts = shapely.get_parts(shapely.from_wkb(payload))
            if parts.size != head.get("n"):
                raise ValueError("count")
        except Exception:  # any damage: drop the entry, rebuild from the source
            self._remove(path)
            return None
        try:
            os.utime(path)  # LRU: a hit makes the entry the most recent
        except OSError:
            pass
        return parts

    def get(self, bbox):
        """Polygons (lon/lat, shapely array) for ``bbox``, or None on a miss.

        The exact entry if present, else the smallest cached bbox that contains ``bbox``,
        clipped to it.
        """
        bbox = tuple(float(v) for v in bbox)
        exact = self.path_for(bbox)
        if exact.is_file():
            head = self._header(exact)
            if head is not None and head.get("source") == self.source:
                parts = self._load(exact, head)
                if parts is not None:
                    return parts
            elif head is None:
                self._remove(exact)
        best = None
        for p in self._entries():
            if p == exact:
                continue
            head = self._header(p)
            if head is None:
                self._remove(p)
                continue
            b = head["bbox"]
            if head.get("source") != self.source or not _contains(b, bbox):
                continue
            area = (b[2] - b[0]) * (b[3] - b[1])
            if best is None or area < best[0]:
                best = (area, p, head)
        if best is None:
            return None
        parts = self._load(best[1], best[2])
        if parts is None:
            return None
        import shapely

        from usvswarm.maps.polygons import polygon_parts

        return polygon_parts(shapely.clip_by_rect(parts, *bbox))

    # -- writing -------------------------------------------------------------------------
    def put(self, bbox, polygons) -> Path | None:
        """Store the polygons of ``bbox``; evict LRU entries beyond the bound. None if not stored."""
        import numpy as np
        import shapely

        from usvswarm.fileio import write_bytes

        bbox = [float(v) for v in bbox]
        polys = np.asarray(polygons, dtype=object).ravel()
        payload = shapely.to_wkb(shapely.geometrycollections(polys))
        head = {"format": FORMAT, "version": VERSION, "source": self.source, "bbox": bbox,
                "n": int(polys.size), "bytes": len(payload),
                "sha256": hashlib.sha256(payload).hexdigest()}
        data = json.dumps(head).encode() + b"\n" + payload
        if len(data) > self.max_bytes:
            return None
        path = self.path_for(bbox)
        try:
            write_bytes(path, data)
        except OSError:
            return None  # an unwritable cache only means no caching
        self.evict(keep=path)
        return path

    def evict(self, keep: Path | None = None) -> list[Path]:
        """Remove least recently used entries until the folder is within ``max_bytes``."""
        stats = []
        for p in self._entries():
            try:
                st = p.stat()
            except OSError:
                continue
            stats.append((st.st_mtime_ns, p.name, p, st.st_size))
        total = sum(s[3] for s in stats)
        removed = []
        for _, _, p, size in sorted(stats):
            if total <= self.max_bytes:
                break
            if keep is not None and p == keep:
                continue
            if self._remove(p):
                total -= size
                removed.append(p)
        return removed

    @staticmethod
    def _remove(path: Path) -> bool:
        try:
            path.unlink()
            return True
        except OSError:
            return False
