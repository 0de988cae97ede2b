"""Tests of usvswarm.viz: figures, report and animation on synthetic runs (fast, low dpi)."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from usvswarm.errors import ExportError, MapError, UsvSwarmError
from usvswarm.maps.grid import GridMap
from usvswarm.metrics import separation_series, shore_distance_series
from usvswarm.sim.result import SimResult
from usvswarm.viz import (
    animate,
    make_run_figures,
    plot_cross_track,
    plot_plan,
    plot_separation,
    plot_shore_clearance,
    plot_speed_refs,
    plot_tracking,
    plot_tracks,
    save_figure,
    write_report,
)
from usvswarm.viz.figures import figure_samples, unwrap_pair, wrap_pi
from usvswarm.viz.report import flatten_metrics, unit_for

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ATTRIB = "© OpenStreetMap contributors (ODbL)"
RES_M = 2.0


# -- fakes ---------------------------------------------------------------------------------
class LinePath:
    """Straight reference path from p0 to p1 (the ParametricPath subset viz uses)."""

    def __init__(self, p0, p1):
        self.p0 = np.asarray(p0, float)
        self.p1 = np.asarray(p1, float)
        self.length = float(np.hypot(*(self.p1 - self.p0)))

    def position(self, s):
        s = np.clip(np.asarray(s, float), 0.0, self.length)[..., None]
        return self.p0 + (self.p1 - self.p0) * s / self.length

    def sample(self, n):
        return self.position(np.linspace(0.0, self.length, int(n)))


def make_grid(attribution=ATTRIB) -> GridMap:
    """200 x 300 cells @ 2 m (600 m east x 400 m north); land in the north strip and SW block."""
    land = np.zeros((200, 300), bool)
    land[:40, :] = True  # north shore, y >= 320 m
    land[170:, :30] = True  # SW block, x < 60 m, y < 60 m
    return GridMap(land, RES_M, name="synthetic", attribution=attribution)


def make_result(n: int, t_n: int = 200, seed: int = 0) -> SimResult:
    """A swarm moving east along y = 200 m at 1 m/s, vehicles on a jittered lattice."""
    rng = np.random.default_rng(seed)
    t = np.arange(t_n) * 1.0
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    offs = np.column_stack([(k % side) - (side - 1) / 2, (k // side) - (side - 1) / 2]) * 8.0
    cen = np.column_stack([100.0 + 1.0 * t, 200.0 + 5.0 * np.exp(-t / 30.0)])
    pos = cen[:, None, :] + offs[None] + rng.normal(0, 0.5, (t_n, n, 2))
    headings = np.full((t_n, n), 0.0) + 0.05 * np.sin(t / 10.0)[:, None]
    speeds = np.full((t_n, n), 1.0) + 0.05 * rng.normal(size=(t_n, n))
    gv = np.stack([np.cos(headings), np.sin(headings)], axis=-1) * speeds[..., None]
    active = np.ones((t_n, n), bool)
    return SimResult(
        t=t,
        positions=pos,
        headings=headings,
        speeds=speeds,
        ground_velocity=gv,
        speed_ref=np.clip(speeds + 0.1 * np.sin(t / 5.0)[:, None], 0.2, 1.5),
        heading_ref=headings + 0.02,
        centroid=pos.mean(axis=1),
        vt_s=np.clip(t * 1.0, 0.0, 400.0),
        along_track_m=2.0 * np.exp(-t / 20.0),
        cross_track_m=5.0 * np.exp(-t / 30.0),
        active=active,
        shore_active=np.zeros((t_n, n), bool),
        arrived=True,
        path_length_m=400.0,
        dt_s=0.1,
    )


PATH = LinePath((100.0, 200.0), (500.0, 200.0))


def is_png(path) -> bool:
    data = open(path, "rb").read()
    if not data.startswith(PNG_MAGIC):
        return False
    with Image.open(path) as im:
        im.verify()
    return True


def all_texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]


# -- save_figure -----------------------------------------------------------------------------
def test_save_figure_writes_valid_png_atomically(tmp_path):
    fig = plot_cross_track(make_result(3, 50), dpi=50)
    out = save_figure(fig, tmp_path / "sub" / "x.png")
    assert out == tmp_path / "sub" / "x.png"
    assert is_png(out)
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["x.png"]  # no temp left


def test_save_figure_trims_like_bbox_tight_from_one_render(tmp_path):
    from matplotlib.patches import Rectangle

    from usvswarm.viz.canvas import PAD_INCHES, new_figure

    fig = new_figure((4.0, 3.0), dpi=100)
    fig.set_layout_engine("none")
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set_xlim(0, 400)
    ax.set_ylim(0, 300)
    ax.add_patch(Rectangle((100, 100), 50, 40, facecolor="k", lw=0))  # 50 x 40 px, 100 dpi
    with Image.open(save_figure(fig, tmp_path / "a.png")) as im:
        pad = round(PAD_INCHES * 100)
        assert abs(im.width - (50 + 2 * pad)) <= 1 and abs(im.height - (40 + 2 * pad)) <= 1
        assert im.mode == "RGB"  # opaque background
        px = np.asarray(im)
        assert (px[pad + 2:-pad - 2, pad + 2:-pad - 2] == 0).all()  # the black box
        assert (px[:pad - 1] == 255).all()  # the white margin
    # the same picture as matplotlib's bbox_inches="tight" on real figures
    fig = plot_cross_track(make_result(3, 50), dpi=60)
    save_figure(fig, tmp_path / "b.png")
    fig.savefig(tmp_path / "c.png", bbox_inches="tight", pad_inches=PAD_INCHES)
    with Image.open(tmp_path / "b.png") as b, Image.open(tmp_path / "c.png") as c:
        assert abs(b.width - c.width) <= 3 and abs(b.height - c.height) <= 3


# -- plan (Fig. 10) ---------------------------------------------------------------------------
def test_plot_plan_draws_map_frame_attribution_and_zooms(tmp_path):
    grid = make_grid()
    trav = grid.clearance_m > 20.0
    cells = np.array([[100, 60 + i] for i in range(100)])
    cells_xy = grid.cells_to_xy(cells)
    wps = cells_xy[[0, 50, 99]]
    fig = plot_plan(grid, trav, cells_xy, wps, PATH, 20.0, wps[0], wps[-1], dpi=50)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "east (m)" and ax.get_ylabel() == "north (m)"
    assert "Fig. 10" in ax.get_title()
    assert ATTRIB in all_texts(fig)
    for num in ("0", "1", "2"):  # numbered waypoints
        assert num in all_texts(fig)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    # zoomed: inside the map, smaller than it, containing start and goal
    assert 0.0 <= x0 < wps[0, 0] and wps[-1, 0] < x1 <= 600.0 and (x1 - x0) < 600.0
    assert 0.0 <= y0 < wps[0, 1] < y1 <= 400.0
    labels = ax.get_legend().get_texts()
    assert any("safety zone" in t.get_text() for t in labels)
    assert is_png(save_figure(fig, tmp_path / "plan.png"))
    # the image really shows the safety tint between water and land
    img = ax.get_images()[0].get_array()  # the shared RGBA map image
    assert img.shape == (200, 300, 4) and (img[..., 3] == 255).all()
    assert tuple(img[45, 150]) != tuple(img[150, 150]) != tuple(img[10, 150])


def test_plot_plan_rejects_wrong_mask_shape():
    grid = make_grid()
    with pytest.raises(MapError, match=r"\(10, 10\)"):
        plot_plan(grid, np.ones((10, 10), bool), [], [], None, 20.0, (1, 1), (2, 2))


def test_no_attribution_text_when_empty():
    fig = plot_tracks(make_result(3, 30), grid=make_grid(attribution=""), dpi=50)
    assert ATTRIB not in all_texts(fig)


# -- tracks (Figs. 12 / 15) ----------------------------------------------------------------------
def test_plot_tracks_small_swarm_has_per_vehicle_legend_and_formations():
    res = make_result(3, 120)
    fig = plot_tracks(res, grid=make_grid(), path=PATH, n_formations=3, dpi=50)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for lab in ("USV 1", "USV 2", "USV 3", "reference path", "barycentre"):
        assert lab in labels
    assert sum(lab.startswith("formation t =") for lab in labels) == 3
    assert len(ax.patches) == 3  # one polygon per formation
    assert ATTRIB in all_texts(fig)
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    p = res.positions.reshape(-1, 2)
    assert x0 < p[:, 0].min() and p[:, 0].max() < x1
    assert y0 < p[:, 1].min() and p[:, 1].max() < y1
    assert (x1 - x0) < 600.0  # zoomed to the tracks, not the whole map
    assert "Fig. 12" in ax.get_title()


def test_plot_tracks_hides_lost_vehicle_after_loss():
    res = make_result(3, 60)
    res.active[30:, 2] = False
    fig = plot_tracks(res, path=PATH, dpi=50)
    line = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "USV 3"][0]
    y = np.asarray(line.get_ydata(), float)
    assert np.isfinite(y[:30]).all() and np.isnan(y[30:]).all()


def test_plot_tracks_large_swarm_is_fast_and_has_no_per_vehicle_legend(tmp_path):
    res = make_result(1000, 200)
    t0 = time.perf_counter()
    fig = plot_tracks(res, grid=make_grid(), path=PATH, dpi=60)
    save_figure(fig, tmp_path / "tracks.png")
    elapsed = time.perf_counter() - t0
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert not any(lab.startswith("USV") for lab in labels)
    assert len(labels) <= 6
    assert elapsed < 10.0, elapsed


def test_result_plot_delegates_to_viz():
    fig = make_result(2, 20).plot(path=PATH)
    assert fig.axes[0].get_xlabel() == "east (m)"


# -- speed refs, tracking -------------------------------------------------------------------------
def test_plot_speed_refs_draws_bounds():
    fig = plot_speed_refs(make_result(3, 80), dpi=50)
    ax = fig.axes[0]
    hy = sorted({round(float(ln.get_ydata()[0]), 6) for ln in ax.get_lines()
                 if len(set(ln.get_ydata())) == 1})
    assert hy == [0.2, 1.5]
    assert ax.get_ylabel() == "reference speed (m/s)" and ax.get_xlabel() == "time (s)"
    assert "Fig. 13" in ax.get_title()


def test_plot_tracking_large_swarm_shows_few_and_says_so():
    fig = plot_tracking(make_result(1000, 50), max_vehicles=4, dpi=40)
    assert len(fig.axes) == 8
    assert "showing 4 of N = 1000" in fig.get_suptitle()
    fig3 = plot_tracking(make_result(3, 50), dpi=40)
    assert len(fig3.axes) == 6 and "N = 3" in fig3.get_suptitle()
    assert fig3.axes[1].get_ylabel() == "psi_1 (deg)"


def test_unwrap_pair_is_continuous_across_pi():
    psi = wrap_pi(np.linspace(0.0, 4 * np.pi, 400))  # two full turns, wrapped
    ref = wrap_pi(psi + 0.1)
    act_u, ref_u = unwrap_pair(psi, ref)
    assert np.max(np.abs(np.diff(act_u))) < 0.1
    assert np.max(np.abs(np.diff(ref_u))) < 0.1
    np.testing.assert_allclose(ref_u - act_u, 0.1, atol=1e-12)
    np.testing.assert_allclose(act_u[-1], 4 * np.pi, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=2, max_size=30),
       st.lists(st.floats(-20, 20), min_size=2, max_size=30))
def test_unwrap_pair_keeps_the_true_error(act, ref):
    n = min(len(act), len(ref))
    a, r = np.array(act[:n]), np.array(ref[:n])
    au, ru = unwrap_pair(a, r)
    assert np.all(np.abs(ru - au) <= np.pi + 1e-9)
    np.testing.assert_allclose(np.cos(ru), np.cos(r), atol=1e-9)
    np.testing.assert_allclose(np.sin(ru), np.sin(r), atol=1e-9)
    np.testing.assert_allclose(np.cos(au), np.cos(a), atol=1e-9)


# -- separation ---------------------------------------------------------------------------------
def test_separation_series_analytic_and_counts_lost_vehicles():
    res = make_result(3, 10)
    res.positions[:] = np.array([[0.0, 0.0], [5.0, 0.0], [12.0, 0.0]])
    sep = separation_series(res)
    np.testing.assert_allclose(sep.min_m, 5.0)
    np.testing.assert_allclose(sep.nn_m[0], [5.0, 5.0, 7.0])
    # a lost vehicle still floats there: it is still an obstacle (as in metrics.json)
    res.active[5:, 0] = False
    sep = separation_series(res)
    np.testing.assert_allclose(sep.min_m[5:], 5.0)
    np.testing.assert_allclose(sep.nn_m[5:, 0], 5.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 40), st.integers(0, 10_000))
def test_separation_series_matches_brute_force_pdist(n, seed):
    from scipy.spatial.distance import pdist

    res = make_result(n, 5, seed=seed)
    res.positions[:] = np.random.default_rng(seed).uniform(0, 50, (5, n, 2))
    brute = [pdist(res.positions[k]).min() for k in range(5)]
    np.testing.assert_allclose(separation_series(res).min_m, brute, rtol=1e-12)


def test_plot_separation_lines_and_large_n_histogram():
    fig = plot_separation(separation_series(make_result(3, 60)), eta_m=3.0, collision_m=2.0,
                          dpi=40)
    ys = {round(float(ln.get_ydata()[0]), 6) for ln in fig.axes[0].get_lines()
          if len(set(ln.get_ydata())) == 1}
    assert {6.0, 2.0} <= ys
    # the min line runs on the median where they coincide (N = 3 in a triangle): drawn
    # after it and thinner, so both stay visible
    lines = list(fig.axes[0].get_lines())
    labels = [ln.get_label() for ln in lines]
    mn = labels.index("min pairwise separation")
    md = labels.index("median nearest-neighbour distance")
    assert mn > md and lines[md].get_linewidth() > lines[mn].get_linewidth()
    big = plot_separation(separation_series(make_result(1000, 50)), eta_m=3.0, collision_m=2.0,
                          dpi=40)
    assert len(big.axes) == 2 and len(big.axes[1].patches) > 0  # histogram bars
    single = plot_separation(separation_series(make_result(1, 20)), eta_m=3.0, collision_m=2.0,
                             dpi=40)
    assert any("no separation" in s for s in all_texts(single))
    with pytest.raises(UsvSwarmError, match="separation_series"):  # draws series, not results
        plot_separation(make_result(3, 10), eta_m=3.0, collision_m=2.0)


# -- shore clearance --------------------------------------------------------------------------
def test_shore_clearance_analytic():
    grid = make_grid()
    res = make_result(2, 4)
    # north shore: land rows 0..39 -> last land row centre at y = (200 - 39 - 0.5) * 2 = 321 m
    res.positions[:] = np.array([[301.0, 300.0], [301.0, 250.0]])  # on a column centre
    shore = shore_distance_series(res, grid)
    np.testing.assert_allclose(shore.distance_m[:, 0], 21.0, atol=1e-9)
    np.testing.assert_allclose(shore.distance_m[:, 1], 71.0, atol=1e-9)
    # one rule: a lost vehicle still floats there, its clearance is still drawn
    res.active[2:, 0] = False
    np.testing.assert_allclose(shore_distance_series(res, grid).distance_m[:, 0], 21.0,
                               atol=1e-9)
    fig = plot_shore_clearance(shore, eta_m=3.0, dpi=40)
    ys = {round(float(ln.get_ydata()[0]), 6) for ln in fig.axes[0].get_lines()
          if len(set(ln.get_ydata())) == 1}
    assert 15.0 in ys


# -- run figures + report ---------------------------------------------------------------------
def run_figures(res, grid, out, metrics, dpi):
    """make_run_figures with the metrics series, as the pipeline calls it."""
    n = figure_samples(res.n_vehicles)
    return make_run_figures(res, grid, PATH, metrics, out, dpi=dpi,
                            separation=separation_series(res, n["separation"]),
                            shore=shore_distance_series(res, grid, n["shore_clearance"]))


def test_make_run_figures_needs_the_metrics_series(tmp_path):
    with pytest.raises(UsvSwarmError, match="separation_series"):
        make_run_figures(make_result(3, 20), make_grid(), PATH, {}, tmp_path)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("n", [3, 1000])
def test_make_run_figures_writes_all_pngs(tmp_path, n):
    res = make_result(n, 150)
    t0 = time.perf_counter()
    figs = run_figures(res, make_grid(), tmp_path, {"min_separation_m": 5.1}, dpi=50)
    elapsed = time.perf_counter() - t0
    names = ["tracks", "formations", "speed_refs", "tracking", "separation", "shore_clearance",
             "cross_track"]
    assert list(figs) == names
    for name in names:
        assert figs[name] == tmp_path / "figures" / f"{name}.png"
        assert is_png(figs[name])
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"{n}.png" for n in names)
    assert elapsed < (20.0 if n == 1000 else 10.0), elapsed


def _some_pngs(tmp_path):
    res = make_result(3, 40)
    return run_figures(res, make_grid(), tmp_path, {}, dpi=40)


def test_write_report_is_self_contained_and_escaped(tmp_path):
    figs = _some_pngs(tmp_path)
    metrics = {
        "min_separation_m": 5.8731,
        "mean_speed_mps": 0.987,
        "duration_s": 123.0,
        "arrived": True,
        "n_vehicles": 3,
        "swarm": {"final_cross_track_m": 0.25},
        "note": "a < b & c",
    }
    scenario = '[swarm]\nn = 3\nname = "<script>alert(1)</script>"\n'
    out = write_report(tmp_path, figs, metrics, scenario, "Run <1>", attribution=ATTRIB)
    assert out == tmp_path / "report.html"
    page = out.read_text(encoding="utf-8")
    imgs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(imgs) == len(figs) == 7
    assert all(base64.b64decode(b).startswith(PNG_MAGIC) for b in imgs)
    assert 'src="http' not in page and "<link" not in page and "<script" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "<title>Run &lt;1&gt;</title>" in page
    assert "a &lt; b &amp; c" in page
    for text in ("min_separation_m", "5.873", "<td>m</td>", "<td>m/s</td>", "<td>s</td>",
                 "swarm.final_cross_track_m", "0.25", "yes", ATTRIB, "usvswarm"):
        assert text in page, text
    assert re.search(r"Generated by usvswarm \d", page)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures", "report.html"]


def test_write_report_takes_attribution_from_metrics_and_rejects_non_png(tmp_path):
    figs = _some_pngs(tmp_path)
    out = write_report(tmp_path, figs, {"map": {"attribution": ATTRIB}}, "", "t")
    assert ATTRIB in out.read_text(encoding="utf-8")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(ExportError, match="bad.png"):
        write_report(tmp_path, {"bad": bad}, {}, "", "t")


def test_metric_units_and_flattening():
    assert unit_for("min_separation_m") == "m"
    assert unit_for("mean_speed_mps") == "m/s"
    assert unit_for("yaw_rate_radps") == "rad/s"
    assert unit_for("time_to_goal_s") == "s"
    assert unit_for("n_vehicles") == ""
    assert flatten_metrics({"a": {"b": 1, "c": {"d": 2}}, "e": 3}) == [
        ("a.b", 1), ("a.c.d", 2), ("e", 3)]


# -- animation ----------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [3, 1000])
def test_animate_writes_gif_with_decimated_frames(tmp_path, n):
    res = make_result(n, 100)
    out = animate(res, make_grid(), PATH, tmp_path / "run.gif", fps=5, max_frames=6, dpi=40,
                  figsize=(3.0, 3.0))
    assert out == tmp_path / "run.gif"
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == 6
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


def test_animate_rejects_bad_formats(tmp_path):
    from matplotlib import animation

    res = make_result(2, 10)
    with pytest.raises(ExportError, match=r"\.avi"):
        animate(res, None, None, tmp_path / "x.avi")
    with pytest.raises(ExportError, match="fps"):
        animate(res, None, None, tmp_path / "x.gif", fps=0)
    if not animation.writers.is_available("ffmpeg"):
        with pytest.raises(ExportError, match="ffmpeg"):
            animate(res, None, None, tmp_path / "x.mp4")
    assert not list(tmp_path.iterdir())


# -- laziness -----------------------------------------------------------------------------------
def test_importing_viz_does_not_import_matplotlib():
    code = "import sys, usvswarm.viz; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
