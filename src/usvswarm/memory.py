"""How much memory a request needs and whether it fits (standard library only).

Used before allocating anything large (maps, the simulation's state and records) so that a
request that cannot fit fails at once with one line saying how much it would need, instead of
numpy's MemoryError or "array is too big" half-way through.
"""

from __future__ import annotations

import os

__all__ = ["available_bytes", "check_fits", "fmt_bytes"]


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_available() -> int | None:
    """Room left under a cgroup v2 memory limit (containers), or None if unlimited."""
    try:
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as f:
            limit = f.read().strip()
        if limit == "max":
            return None
        with open("/sys/fs/cgroup/memory.current", encoding="ascii") as f:
            used = int(f.read().strip())
        return max(0, int(limit) - used)
    except (OSError, ValueError):
        return None


def available_bytes() -> int | None:
    """Memory a new allocation can use now, bytes (None when the platform does not say).

    Linux ``MemAvailable`` (free + reclaimable cache), else ``sysconf`` free pages, bounded by
    the room left under a cgroup v2 limit.
    """
    avail = _meminfo_available()
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = None
    cg = _cgroup_available()
    if cg is not None:
        avail = cg if avail is None else min(avail, cg)
    return avail


def fmt_bytes(n: float) -> str:
    """``1.5 GiB``-style size."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024.0
    return f"{n:.1f} EiB"  # pragma: no cover


def check_fits(need_bytes: float, what: str, error: type[Exception], hint: str = "") -> None:
    """Raise ``error`` (one line: what, how much it needs, how much is available) when
    ``need_bytes`` exceeds the available memory; do nothing when that is unknown."""
    avail = available_bytes()
    if avail is not None and need_bytes > avail:
        msg = f"{what} needs {fmt_bytes(need_bytes)} of memory, {fmt_bytes(avail)} available"
        raise error(msg + (f": {hint}" if hint else ""))
