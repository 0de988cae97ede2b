"""The outputs of a run folder after the simulation: trajectories.csv, figures, report.html,
replay.html, the animation and the exports (:func:`write_outputs`, called by
:func:`usvswarm.pipeline.run_scenario`).

The metrics series the figures draw are computed here (viz draws, metrics derives). When a
second core pays, a forked worker writes trajectories.csv, the exports and part of the
figures while this process draws the rest; the files are the same as in one process.
"""

from __future__ import annotations

from pathlib import Path

from usvswarm.scenario import dump_scenario

__all__ = ["write_outputs", "write_replay", "write_trajectories_csv"]


def write_replay(run_dir, vt_s=None) -> Path:
    """``run_dir/replay.html`` from a run folder (written or rewritten, atomically).

    Reads the folder (:func:`usvswarm.viz.replay_run.load_run`), takes the strip's series
    from :mod:`usvswarm.metrics` and hands both to the page writer (viz draws, metrics
    derives). ``vt_s``: see :func:`usvswarm.viz.replay.write_replay_page`.
    """
    from usvswarm.maps.grid import GridMap
    from usvswarm.metrics.series import (
        min_separation_per_instant,
        min_shore_distance_per_instant,
    )
    from usvswarm.viz.replay import write_replay_page
    from usvswarm.viz.replay_run import load_run

    run = load_run(run_dir)
    shore = None
    if run.land is not None and run.land.any():
        grid = GridMap(run.land, run.resolution_m)
        shore = min_shore_distance_per_instant(run.positions, grid)
    strip = (min_separation_per_instant(run.positions), shore)
    return write_replay_page(run, run_dir, vt_s=vt_s, strip=strip)


def write_trajectories_csv(result, out: Path) -> Path:
    """``trajectories.csv``: one row per (t, vehicle), the columns of ``SimResult.to_frame``."""
    from usvswarm.fileio import atomic_write

    frame = result.to_frame()
    return atomic_write(out / "trajectories.csv",
                        lambda p: frame.to_csv(p, index=False, float_format="%.6f"))


# --------------------------------------------------------------------------------------
# trajectories, figures, report, animation and exports of a run folder
#: Run figures a second process draws (after trajectories.csv and the exports) while this one
#: draws the map figures (plan, tracks, formations) and the time series of the vehicles:
#: about half the CPU time each (measured on the demo).
_CHILD_FIGURES = ("speed_refs", "separation", "shore_clearance")

#: What a forked output worker inherits from this process (nothing large is pickled).
_FORKED: dict = {}


def _second_process_pays() -> bool:
    """A forked helper process for the outputs: with >= 2 usable cores, where fork exists,
    from the main thread of a non-daemon process (a sweep worker keeps to one process)."""
    import multiprocessing
    import os
    import threading

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return (cores >= 2 and "fork" in multiprocessing.get_all_start_methods()
            and threading.current_thread() is threading.main_thread()
            and not multiprocessing.current_process().daemon)


def _forked_outputs(names: tuple, export: bool) -> dict:
    """In the forked worker: trajectories.csv, the exports (which read it), the figures."""
    st = _FORKED
    done: dict = {"trajectories.csv": write_trajectories_csv(st["result"], st["out"])}
    if export:
        from usvswarm.export import export_run

        done["export"] = export_run(st["out"])
    if names:
        done["figures"] = _run_figures(st, names)
    return done


def _run_figures(st: dict, names) -> dict:
    from usvswarm.viz.run_figures import make_run_figures

    return make_run_figures(st["result"], st["grid"], st["path"], st["metrics"], st["out"],
                            eta_m=st["eta_m"], collision_m=st["collision_m"],
                            separation=st["separation"], shore=st["shore"], only=names)


def write_outputs(sc, plan, result, metrics: dict, out: Path,
                   animate: bool) -> dict:
    """trajectories.csv, plan.png, the run figures, report.html, the animation, the exports.

    The metrics series the figures draw are computed here (viz draws, metrics derives). When
    a second core pays, a forked worker writes trajectories.csv, the exports and some of the
    figures while this process draws the rest; the files are the same as in one process.
    """
    files: dict = {}
    draw = sc.outputs.figures or sc.outputs.report
    export = bool(sc.outputs.export and plan.grid.georef is not None)
    st: dict = {}
    if draw:
        from usvswarm.metrics import separation_series, shore_distance_series
        from usvswarm.viz.run_figures import RUN_FIGURES, figure_samples

        samples = figure_samples(result.n_vehicles)
        st = {"result": result, "grid": plan.grid, "path": plan.path, "metrics": metrics,
              "out": out, "eta_m": sc.swarm.eta_m, "collision_m": sc.outputs.collision_m,
              "separation": separation_series(result, samples["separation"]),
              "shore": shore_distance_series(result, plan.grid, samples["shore_clearance"])}
    child_names = _CHILD_FIGURES if draw else ()
    pool = None
    future = None
    if (draw or export) and _second_process_pays():
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        _FORKED.clear()
        _FORKED.update(st, result=result, out=out)
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"))
        future = pool.submit(_forked_outputs, child_names, export)
    else:
        files["trajectories.csv"] = write_trajectories_csv(result, out)
    try:
        if sc.outputs.figures:
            from usvswarm.viz.canvas import save_figure

            files["plan.png"] = save_figure(plan.plot(), out / "plan.png")
        figs: dict = {}
        if draw:
            mine = tuple(n for n in RUN_FIGURES if future is None or n not in child_names)
            figs = _run_figures(st, mine)
        forked = future.result() if future is not None else {}
        if "trajectories.csv" in forked:
            files["trajectories.csv"] = forked["trajectories.csv"]
        if draw:
            figs.update(forked.get("figures", {}))
            figs = {n: figs[n] for n in RUN_FIGURES if n in figs}
            if "plan.png" in files:
                figs = {"plan": files["plan.png"], **figs}
            files["figures"] = figs
            if sc.outputs.report:
                from usvswarm.viz.report import write_report

                files["replay.html"] = write_replay(out, vt_s=result.vt_s)
                files["report.html"] = write_report(out, figs, metrics, dump_scenario(sc),
                                                    title=f"usvswarm run: {sc.name}",
                                                    attribution=plan.grid.attribution or None)
        if animate:
            from usvswarm.viz.animate import animate as _animate

            files["animation"] = _animate(result, plan.grid, plan.path,
                                          out / "figures" / "swarm.gif")
        if export:
            if future is None:
                from usvswarm.export import export_run

                files["export"] = export_run(out)
            else:
                files["export"] = forked["export"]
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
            _FORKED.clear()
    return files
