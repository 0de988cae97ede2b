"""The scenario files the unit tests write: small runs on the built-in open-water map."""

from __future__ import annotations


def open_water_toml(size_px, start_m, goal_m, extra: str = "", *, name: str | None = None,
                    resolution_m: float = 2.0, safety_m: float = 0.0) -> str:
    """TOML text of a scenario on the open-water map of ``size_px`` (W, H) cells: ``[map]``
    and ``[planner]`` (start and goal in map metres), then ``extra`` as given (more keys of
    ``[planner]`` first, then further tables)."""
    head = f'name = "{name}"\n' if name is not None else ""
    return (
        f"{head}[map]\n"
        f'source = "open-water"\n'
        f"resolution_m = {float(resolution_m)!r}\n"
        f"size_px = [{int(size_px[0])}, {int(size_px[1])}]\n"
        f"[planner]\n"
        f"start_m = [{float(start_m[0])!r}, {float(start_m[1])!r}]\n"
        f"goal_m = [{float(goal_m[0])!r}, {float(goal_m[1])!r}]\n"
        f"safety_m = {float(safety_m)!r}\n"
        + extra.lstrip("\n")
    )
