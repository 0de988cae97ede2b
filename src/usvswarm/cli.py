"""Command line: thin commands over :mod:`usvswarm.pipeline` (nothing imports this module).

Every user error exits with code 2 and one line on stderr naming what and where.

Longer than ~400 lines on purpose: it is the whole user-facing surface (ten subcommands,
their argument checks and one-line errors) in one place, each command a few lines over
the library; heavy packages are imported inside the commands, so ``usvswarm --help``
loads no kernel.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from usvswarm.errors import UsvSwarmError
from usvswarm.params.planning import SAFETY_M_DEFAULT

PROG = "usvswarm"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), as for every other bad input."""

    def error(self, message):  # noqa: D401
        self.exit(2, f"{self.prog}: error: {message}\n")


class CliError(UsvSwarmError):
    pass


def _pair(text: str, flag: str) -> tuple[float, float]:
    parts = text.replace(";", ",").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        vals = float(parts[0]), float(parts[1])
    except ValueError:
        raise CliError(f"{flag} {text!r}: expected two numbers 'A,B'") from None
    if not all(map(_finite, vals)):
        raise CliError(f"{flag} {text!r}: values must be finite")
    return vals


def _finite(v: float) -> bool:
    return v == v and abs(v) != float("inf")


def _positive(text: str, flag: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CliError(f"{flag} {text!r}: expected a number") from None
    if not (_finite(v) and v > 0):
        raise CliError(f"{flag} {text!r}: must be a positive number")
    return v


def _bbox(text: str) -> tuple[float, float, float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 4:
            raise ValueError
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise CliError(f"--bbox {text!r}: expected LON_MIN,LAT_MIN,LON_MAX,LAT_MAX") from None
    if not all(map(_finite, vals)):
        raise CliError(f"--bbox {text!r}: values must be finite")
    return vals


def _progress_enabled(args) -> bool:
    return not getattr(args, "no_progress", False) and sys.stderr.isatty()


def _default_out(base: str = "usvswarm-out") -> Path:
    """./usvswarm-out, or the first free ./usvswarm-out-N (never overwrite silently)."""
    p = Path(base)
    if not p.exists() or (p.is_dir() and not any(p.iterdir())):
        return p
    k = 2
    while Path(f"{base}-{k}").exists():
        k += 1
    return Path(f"{base}-{k}")


# --------------------------------------------------------------------------------------
def cmd_run(args) -> int:
    from usvswarm.scenario import SEED_MAX, load_scenario

    sc = load_scenario(args.scenario)
    if args.vehicles is not None:
        sc = sc.with_vehicles(args.vehicles)
    if args.seed is not None:
        import dataclasses

        if not 0 <= args.seed <= SEED_MAX:
            raise CliError(f"--seed {args.seed}: must be an integer in [0, 2**63 - 1]")
        sc = sc.replace(sim=dataclasses.replace(sc.sim, seed=args.seed))
    return _run_and_report(sc, args)


def cmd_demo(args) -> int:
    from usvswarm.scenario import load_scenario

    sc = load_scenario("portsmouth")
    sc = sc.with_vehicles(args.vehicles)
    return _run_and_report(sc, args)


def _run_and_report(sc, args) -> int:
    from usvswarm.pipeline import run_scenario

    out = Path(args.out) if args.out else _default_out()
    _first_run_notice()
    bar = None
    if _progress_enabled(args):
        from tqdm import tqdm

        bar = tqdm(total=round(sc.sim.t_max_s), unit="sim-s", desc=f"{sc.name} ({sc.initial.n_vehicles} USVs)",
                   leave=False)

    def progress(t_s: float, done: bool = False):
        if bar is not None:
            bar.n = min(round(t_s), bar.total)
            bar.refresh()

    try:
        outcome = run_scenario(sc, out, overwrite=args.overwrite, progress=progress,
                               animate=True if args.animate else None)
    finally:
        if bar is not None:
            bar.close()
    m = outcome.metrics
    print(_summary(sc, m, outcome.out_dir, "report.html" in outcome.files))
    return 0


def _fmt(v, unit="", digits=2):
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}{unit}"
    return f"{v}{unit}"


def _summary(sc, m: dict, out: Path, report: bool) -> str:
    """The run's summary lines; ``report``: the run wrote report.html."""
    lines = [
        f"{sc.name}: {m['n_vehicles']} USVs, path {m['path_length_m']:.0f} m, "
        f"arrived {_fmt(m['arrived'])} after {m['duration_s']:.1f} s",
        f"  min separation {_fmt(m['min_separation_m'], ' m')}  near misses {m['near_misses']}  "
        f"collisions {m['collisions']}  groundings {m['groundings']}  "
        f"min shore distance {_fmt(m['min_shore_distance_m'], ' m')}",
        _safety_line(sc, m),
        f"  barycentre cross-track error: final {_fmt(m.get('centroid_xte_final_m'), ' m', 3)}, "
        f"RMS {_fmt(m.get('centroid_xte_rms_m'), ' m', 3)} "
        f"(second half {_fmt(m.get('centroid_xte_rms_second_half_m'), ' m', 3)}); speed refs in "
        f"[{m['speed_ref_min_mps']:.2f}, {m['speed_ref_max_mps']:.2f}] m/s",
        f"  simulated in {m['sim_wall_time_s']:.2f} s wall{_compile_note()}; outputs in {out}/"
        + (" (report.html)" if report else ""),
    ]
    if "ships" in m:  # traffic (usvswarm.traffic)
        ok = sum(s["compliant"] for s in m["ships"])
        lines.insert(2, f"  ships {len(m['ships'])}: min ship distance "
                        f"{_fmt(m['min_ship_distance_m'], ' m')}  ship collisions "
                        f"{m['ship_collisions']}  ship near misses {m['ship_near_misses']}  "
                        f"COLREGs compliant {ok}/{len(m['ships'])}")
    return "\n".join(lines)


def _safety_line(sc, m: dict) -> str:
    """The safety law and the sensing the run had: which of the laws a summary is about."""
    from usvswarm.params.sensing import SafetyLaw

    if sc.swarm.safety is SafetyLaw.PAPER:
        law = "paper (no filter)"
    else:
        law = "barrier filter" + (
            f" (acted in {100 * m['barrier_active_fraction']:.1f} % of vehicle records)"
            if "barrier_active_fraction" in m else "")
    sn = sc.sensing
    sigma, tau = sc.gnss
    parts = [f"GNSS {sigma:g} m" + (f" (tau {tau:g} s)" if tau > 0 else " (white)")] if sigma > 0 else []
    if sn.relative:
        parts.append(f"relative sensor {sn.relative_range_noise_m:g} m / "
                     f"{sn.relative_bearing_noise_deg:g} deg at {sn.relative_rate_hz:g} Hz")
    if not sn.ideal_comm:
        parts.append(f"radio {sn.broadcast_hz:g} Hz, latency {sn.latency_s:g} s, "
                     f"loss {100 * sn.packet_loss:g} %"
                     + (f", range {sn.radio_range_m:g} m" if sn.radio_range_m is not None else ""))
    return f"  safety law: {law}; sensing: {', '.join(parts) if parts else 'ideal'}"


def _first_run_notice() -> None:
    """Say, before a silent wait, that this run compiles the kernels (a cold cache); on
    stdout: stderr is the one line of an error, if one follows."""
    if _kernels_not_cached():
        print("usvswarm: compiling the simulation kernels (the first run after an install or "
              "upgrade: about 1.5 minutes on 2 cores; later runs load them from the cache)",
              flush=True)


def _kernels_not_cached() -> bool:
    """True if the serial step loop has no valid entry in numba's cache (so this run
    compiles it: say so before a silent wait); False when unknown (numba internals)."""
    try:
        from usvswarm.sim.engine import KERNELS

        return not KERNELS[0]._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - a note only
        return False


def _compile_note() -> str:
    """Say so when the wall time includes numba's one-time compilation (first run)."""
    try:
        from usvswarm.sim.engine import KERNELS, KERNELS_UNCACHED

        def compiled(kernels):
            return any(sum(k.stats.cache_misses.values()) for k in kernels)

        if compiled(KERNELS):
            return " (includes one-time numba compilation; later runs load it from the cache)"
        if compiled(KERNELS_UNCACHED):
            return " (includes compiling the threaded step loop, once per process)"
    except Exception:  # noqa: BLE001 - a note only
        pass
    return ""


def _point_args(args, end: str, grid):
    from usvswarm.pipeline import resolve_point

    m = getattr(args, end)
    px = getattr(args, f"{end}_px")
    ll = getattr(args, f"{end}_lonlat")
    given = [v for v in (m, px, ll) if v is not None]
    if len(given) != 1:
        raise CliError(f"give exactly one of --{end}, --{end}-px, --{end}-lonlat")
    return resolve_point(
        grid, end,
        _pair(m, f"--{end}") if m else None,
        _pair(px, f"--{end}-px") if px else None,
        _pair(ll, f"--{end}-lonlat") if ll else None,
    )


def cmd_plan(args) -> int:
    from usvswarm.pipeline import make_plan, prepare_out_dir, write_plan_outputs
    from usvswarm.scenario import PathKind

    if args.resolution_m is not None:
        res = _positive(args.resolution_m, "--resolution-m")
    else:
        res = None
    bbox = _bbox(args.bbox) if args.bbox else None
    draught = _positive(args.draught_m, "--draught-m") if args.draught_m else None
    if args.map:
        from usvswarm.maps.io import load_map

        grid = load_map(Path(args.map), res, bbox=bbox, draught_m=draught)
    else:
        if res is not None or bbox is not None or draught is not None:
            raise CliError("--resolution-m, --bbox and --draught-m need --map "
                           "(the built-in map is fixed: 800 x 800 at 3.6 m)")
        from usvswarm.maps.coastline import portsmouth

        grid = portsmouth()
    start = _point_args(args, "start", grid)
    goal = _point_args(args, "goal", grid)
    try:
        safety = SAFETY_M_DEFAULT if args.safety_m is None else float(args.safety_m)
    except ValueError:
        raise CliError(f"--safety-m {args.safety_m!r}: expected a number") from None
    if not (_finite(safety) and safety >= 0):
        raise CliError(f"--safety-m {args.safety_m!r}: must be >= 0")
    current = _pair(args.current, "--current") if args.current else None
    speed = _positive(args.speed_mps, "--speed-mps") if args.speed_mps else None
    if current is not None and speed is None:
        raise CliError("--current needs --speed-mps (the USV speed through water)")
    kind = PathKind.POLYNOMIAL if args.path == "polynomial" else PathKind.SPLINE
    plan = make_plan(grid, start, goal, safety_m=safety, current_en=current, speed_mps=speed,
                     kind=kind)
    out = prepare_out_dir(args.out or "usvswarm-plan", overwrite=True)
    write_plan_outputs(plan, out, figure=not args.no_figure)
    r = plan.route
    print(
        f"plan: {len(r.cells)} cells, cost {r.cost:.1f} {r.cost_unit}, {r.expanded} expanded, "
        f"{len(plan.waypoints_xy)} waypoints, path {plan.path.length:.1f} m, "
        f"min clearance {plan.path_min_clearance_m:.1f} m (safety {safety:g} m) -> {out}/plan.json"
    )
    return 0


def cmd_map(args) -> int:
    from usvswarm.maps.coastline import map_from_bbox
    from usvswarm.maps.io import save_map

    bbox = _bbox(args.bbox)
    res = _positive(args.resolution_m, "--resolution-m")
    load: dict = {}
    grid = map_from_bbox(*bbox, resolution_m=res, load_info=load)
    path = save_map(grid, Path(args.out))
    print(f"map: {grid.height} x {grid.width} cells at {res:g} m, land {grid.land.mean():.1%} -> {path}")
    if load and not load["cached"]:  # say the one-time cost, like the compile note
        where = (f"cached in {load['cache_path']}, so a map of this area takes about a second "
                 "next time" if load["cache_path"] else "not cached: the cache folder is not writable")
        print(f"map: loading the OpenStreetMap land polygons took {load['seconds']:.1f} s ({where})",
              file=sys.stderr)
    return 0


def cmd_scenario(args) -> int:
    from usvswarm.scenario import (
        BUILTIN_SCENARIOS,
        builtin_scenario_text,
        dump_scenario,
        load_scenario,
    )

    if args.action == "list":
        for name in BUILTIN_SCENARIOS:
            print(name)
        return 0
    if not args.name:
        raise CliError("scenario show: give a scenario name or file")
    if args.resolved:
        print(dump_scenario(load_scenario(args.name)), end="")
    elif args.name in BUILTIN_SCENARIOS:
        print(builtin_scenario_text(args.name), end="")
    else:
        print(dump_scenario(load_scenario(args.name)), end="")
    return 0


def cmd_export(args) -> int:
    from usvswarm.export import export_run, parse_formats

    formats = parse_formats(args.format)
    written = export_run(Path(args.run_dir), formats)
    n = sum(len(v) for v in written.values())
    print(f"export: {n} files in {Path(args.run_dir) / 'export'}")
    return 0


def cmd_replay(args) -> int:
    from usvswarm.outputs import write_replay

    page = write_replay(Path(args.run_dir))
    print(f"replay: {page} ({os.path.getsize(page) / 1e6:.1f} MB); open it in a browser")
    return 0


def cmd_sweep(args) -> int:
    from usvswarm.sweep import run_sweep_cli

    return run_sweep_cli(args, before_runs=_first_run_notice)


def cmd_imazu(args) -> int:
    from usvswarm.imazu import parse_cases, run_imazu

    if args.vehicles < 1:
        raise CliError(f"--vehicles {args.vehicles}: must be >= 1")
    run_imazu(args.vehicles, parse_cases(args.cases), Path(args.out or "usvswarm-imazu"))
    return 0


# --------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    from usvswarm import __version__

    p = _Parser(prog=PROG, description="USV swarm guidance and navigation (Singh et al. 2020).")
    p.add_argument("--version", action="version", version=f"usvswarm {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    def run_opts(sp):
        sp.add_argument("--out", help="output folder (default ./usvswarm-out, never overwritten)")
        sp.add_argument("--overwrite", action="store_true", help="allow writing into a non-empty --out")
        sp.add_argument("--animate", action="store_true", help="also write figures/swarm.gif")
        sp.add_argument("--no-progress", action="store_true", help="no progress bar")

    d = sub.add_parser("demo", help="the paper's swarm through Portsmouth Harbour (3 USVs)")
    d.add_argument("--vehicles", type=int, default=3, help="number of USVs (default 3)")
    run_opts(d)
    d.set_defaults(func=cmd_demo)

    r = sub.add_parser("run", help="run a scenario file or built-in scenario")
    r.add_argument("scenario", help="SCENARIO.toml or a built-in name (usvswarm scenario list)")
    r.add_argument("--vehicles", type=int, help="override initial.n_vehicles")
    r.add_argument("--seed", type=int, help="override sim.seed")
    run_opts(r)
    r.set_defaults(func=cmd_run)

    pl = sub.add_parser("plan", help="constrained A* + waypoints + smooth path on a map")
    pl.add_argument("--map", help="PNG/NPY/GeoTIFF/GeoJSON/... (default: built-in Portsmouth)")
    pl.add_argument("--resolution-m", help="cell size of --map in metres")
    pl.add_argument("--bbox", help="LON_MIN,LAT_MIN,LON_MAX,LAT_MAX window of a vector --map")
    pl.add_argument("--draught-m", help="S-57 charts: DEPARE shallower than this is not navigable")
    for end in ("start", "goal"):
        pl.add_argument(f"--{end}", help=f"{end} X,Y in map metres")
        pl.add_argument(f"--{end}-px", help=f"{end} COL,ROW in image pixels (as Table 1)")
        pl.add_argument(f"--{end}-lonlat", help=f"{end} LON,LAT in degrees (WGS84)")
    pl.add_argument("--safety-m", type=str, default=None, help=f"safety distance from land, m (default {SAFETY_M_DEFAULT:g})")
    pl.add_argument("--current", help="uniform current E,N in m/s (cost becomes travel time)")
    pl.add_argument("--speed-mps", help="USV speed through water for the time cost")
    pl.add_argument("--path", choices=["spline", "polynomial"], default="spline")
    pl.add_argument("--out", help="output folder (default ./usvswarm-plan)")
    pl.add_argument("--no-figure", action="store_true")
    pl.set_defaults(func=cmd_plan)

    m = sub.add_parser("map", help="build a land/water map of any coastal place (OSM data)")
    m.add_argument("--bbox", required=True, help="LON_MIN,LAT_MIN,LON_MAX,LAT_MAX")
    m.add_argument("--resolution-m", required=True)
    m.add_argument("--out", required=True, help="FILE.tif (GeoTIFF), .npy or .png (+ .json sidecar)")
    m.set_defaults(func=cmd_map)

    s = sub.add_parser("scenario", help="list or show built-in scenarios")
    s.add_argument("action", choices=["show", "list"])
    s.add_argument("name", nargs="?")
    s.add_argument("--resolved", action="store_true", help="print with every default filled in")
    s.set_defaults(func=cmd_scenario)

    e = sub.add_parser("export", help="export a run folder to GIS / mission formats")
    e.add_argument("run_dir")
    e.add_argument("--format", default="all",
                   help="comma list of geojson,gpx,kml,qgc-wpl,moos,parquet,csv or 'all'")
    e.set_defaults(func=cmd_export)

    rp = sub.add_parser("replay", help="write (or rewrite) a run folder's interactive replay.html")
    rp.add_argument("run_dir", help="a run folder written by usvswarm run / demo")
    rp.set_defaults(func=cmd_replay)

    sw = sub.add_parser("sweep", help="Monte-Carlo sweep on Dask")
    sw.add_argument("sweep", nargs="?", help="SWEEP.toml")
    sw.add_argument("--example", action="store_true", help="run the built-in example sweep")
    sw.add_argument("--out", help="output folder (default ./usvswarm-sweep)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    sw.add_argument("--scheduler", help="tcp://host:port of an existing Dask scheduler")
    sw.add_argument("--resume", action="store_true", help="run only the runs missing in --out")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(func=cmd_sweep)

    im = sub.add_parser("imazu", help="the 22 Imazu (1987) ship encounters, COLREGs on and off")
    im.add_argument("--vehicles", type=int, default=3, help="number of USVs (default 3)")
    im.add_argument("--cases", default="1-22", help="cases, e.g. 1-22 or 1,4,7-9")
    im.add_argument("--out", help="output folder for imazu.csv and imazu.html "
                                  "(default ./usvswarm-imazu)")
    im.set_defaults(func=cmd_imazu)
    return p


_VALUE_FLAGS = ("--start", "--goal", "--start-px", "--goal-px", "--start-lonlat", "--goal-lonlat",
                "--current", "--bbox")


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--start-lonlat -1.1,50.8`` work: argparse would read ``-1.1,50.8`` as an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in _VALUE_FLAGS and i + 1 < len(argv) and argv[i + 1][:1] == "-" \
                and argv[i + 1][1:2] in tuple("0123456789."):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _check_environment() -> None:
    """Settings numba reads at import and rejects with a traceback: check them first."""
    value = os.environ.get("NUMBA_NUM_THREADS")
    if value is not None and not (value.strip().isdigit() and int(value) > 0):
        raise CliError(f"environment NUMBA_NUM_THREADS={value!r}: must be a positive integer "
                       "(the number of threads for large swarms)")


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(_join_negative_values(argv))
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        _check_environment()
        return int(args.func(args) or 0)
    except UsvSwarmError as exc:
        msg = " ".join(str(exc).split("\n"))
        print(f"{PROG} {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # one line, never a traceback, unless USVSWARM_DEBUG is set
        if os.environ.get("USVSWARM_DEBUG"):
            raise
        print(f"{PROG} {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(set USVSWARM_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
