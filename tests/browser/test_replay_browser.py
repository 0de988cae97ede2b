"""replay.html in a real headless Chromium, opened from disk with the network cut off."""

from __future__ import annotations

import base64
import io
import os

import numpy as np
import pytest
from PIL import Image


def _pixels(data_url: str) -> np.ndarray:
    raw = base64.b64decode(data_url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"), dtype=np.int16)


def _assert_clean(p):
    assert p.errors == [], p.errors
    assert p.blocked == [], p.blocked
    assert p.requests == [p.url], p.requests  # nothing beyond the file itself


@pytest.fixture
def replay(synthetic_run, open_page):
    """(the synthetic run's replay.html opened offline, the run's info)."""
    root, info = synthetic_run
    return open_page(root / "replay.html"), info


def test_page_loads_offline_without_errors(replay):
    p, info = replay
    page = p.page
    assert page.evaluate("usvswarmReplay.n") == info["n"]
    assert page.evaluate("usvswarmReplay.frames") == len(info["t"])
    assert "OpenStreetMap contributors" in page.inner_text("#credit")
    assert page.is_visible("#credit")
    # the map really is drawn: water and land colours both present on the canvas
    px = _pixels(p.canvas_url())
    water = np.all(np.abs(px - np.array([214, 234, 248])) <= 2, axis=2)
    land = np.all(np.abs(px - np.array([216, 200, 160])) <= 2, axis=2)
    assert water.mean() > 0.1 and land.mean() > 0.01
    page.wait_for_timeout(200)
    _assert_clean(p)


def test_slider_changes_the_drawing_and_the_clock(replay):
    p, _ = replay
    page = p.page
    before, clock0 = p.canvas_url(), page.inner_text("#clock")
    strip0 = p.canvas_url("#strip")
    page.locator("#slider").fill("300")
    page.wait_for_timeout(100)
    after = p.canvas_url()
    assert after != before
    diff = np.any(_pixels(after) != _pixels(before), axis=2)
    assert diff.sum() > 50  # vehicles, trails and links moved, not one pixel of noise
    assert page.evaluate("usvswarmReplay.time") == pytest.approx(300.0)
    assert page.inner_text("#clock") != clock0
    assert p.canvas_url("#strip") != strip0  # the current-instant marker moved
    _assert_clean(p)


def test_play_advances_time_and_keyboard_controls(replay):
    p, _ = replay
    page = p.page
    page.evaluate("usvswarmReplay.setSpeed(20)")
    t_start = page.evaluate("usvswarmReplay.time")
    page.click("#play")
    page.wait_for_timeout(700)
    assert page.evaluate("usvswarmReplay.playing")
    t_play = page.evaluate("usvswarmReplay.time")
    assert t_play > t_start + 2.0
    page.keyboard.press("Space")  # pause
    assert not page.evaluate("usvswarmReplay.playing")
    t_paused = page.evaluate("usvswarmReplay.time")
    page.wait_for_timeout(300)
    assert page.evaluate("usvswarmReplay.time") == t_paused
    page.keyboard.press("ArrowRight")
    t_step = page.evaluate("usvswarmReplay.time")
    assert t_paused < t_step <= t_paused + 1.0 + 1e-6  # one recorded instant (1 s) on
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    assert page.evaluate("usvswarmReplay.time") < t_step
    page.keyboard.press("Space")
    assert page.evaluate("usvswarmReplay.playing")
    _assert_clean(p)


def test_zoom_and_pan_move_the_view(replay):
    p, _ = replay
    page = p.page
    box = page.locator("#view").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    a = page.evaluate("usvswarmReplay.vehicleClient(0)")
    page.mouse.move(cx, cy)
    page.mouse.wheel(0, -400)  # zoom in around the cursor
    page.wait_for_timeout(100)
    b = page.evaluate("usvswarmReplay.vehicleClient(0)")
    # zoom about the cursor: the vehicle moves away from it, in the same direction
    assert np.hypot(b[0] - cx, b[1] - cy) > 1.5 * np.hypot(a[0] - cx, a[1] - cy)
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 80, cy + 30, steps=4)
    page.mouse.up()
    c = page.evaluate("usvswarmReplay.vehicleClient(0)")
    assert c[0] - b[0] == pytest.approx(80, abs=1.5) and c[1] - b[1] == pytest.approx(30, abs=1.5)
    _assert_clean(p)


def test_hover_shows_the_vehicle_tooltip(replay):
    p, info = replay
    page = p.page
    page.evaluate("usvswarmReplay.setTime(50)")
    page.wait_for_timeout(50)
    x, y = page.evaluate("usvswarmReplay.vehicleClient(2)")
    page.mouse.move(x + 1, y)
    page.wait_for_timeout(100)
    assert page.is_visible("#tooltip")
    text = page.inner_text("#tooltip")
    assert "USV 2" in text and "lost" not in text
    assert "speed 1.00 m/s" in text
    assert "heading 0.0" in text  # due east, map frame
    assert "nearest neighbour 12.0 m" in text  # line abreast at 12 m
    page.mouse.move(5, 5)
    page.wait_for_timeout(50)
    assert not page.is_visible("#tooltip")
    # the lost vehicle says so
    page.evaluate("usvswarmReplay.setTime(300)")
    page.wait_for_timeout(50)
    x, y = page.evaluate(f"usvswarmReplay.vehicleClient({info['lost'][0]})")
    page.mouse.move(x, y)
    page.wait_for_timeout(100)
    assert f"USV {info['lost'][0]} (lost)" in page.inner_text("#tooltip")
    _assert_clean(p)


def test_strip_click_jumps_to_that_instant(replay):
    p, info = replay
    page = p.page
    box = page.locator("#strip").bounding_box()
    left, right = 60, 12  # the strip's plot margins (px)
    frac = 0.75
    page.mouse.click(box["x"] + left + frac * (box["width"] - left - right), box["y"] + 40)
    t_end = float(info["t"][-1])
    assert page.evaluate("usvswarmReplay.time") == pytest.approx(frac * t_end, abs=0.01 * t_end)
    _assert_clean(p)


def test_ships_and_domains_are_drawn(replay):
    p, _ = replay
    page = p.page
    page.evaluate("usvswarmReplay.setTime(100)")  # ferry at (400, 120), heading north
    page.wait_for_timeout(50)
    hull = page.evaluate("usvswarmReplay.worldClient(400, 120)")
    ahead = page.evaluate("usvswarmReplay.worldClient(400, 120 + 60)")  # 2 L: domain only
    box = page.locator("#view").bounding_box()
    px = _pixels(p.canvas_url())
    def at(pt):
        return px[int(round(pt[1] - box["y"])), int(round(pt[0] - box["x"]))]

    assert np.all(at(hull) < 110), at(hull)  # dark hull
    water = np.array([214, 234, 248])
    dom = at(ahead)
    assert np.any(np.abs(dom - water) > 6) and dom[0] > dom[2] - 40, dom  # orange-tinted
    assert page.evaluate("usvswarmReplay.ships") == ["ferry"]
    _assert_clean(p)


def test_pipeline_writes_the_replay_and_report_links_it(tmp_path, open_page):
    """A short Portsmouth run through the pipeline: replay.html with its virtual target."""
    import dataclasses
    import json
    import re

    from usvswarm.pipeline import run_scenario
    from usvswarm.scenario import load_scenario

    sc = load_scenario("portsmouth")
    sc = sc.replace(sim=dataclasses.replace(sc.sim, t_max_s=120.0),
                    outputs=dataclasses.replace(sc.outputs, export=False))
    outcome = run_scenario(sc, tmp_path / "run")
    page_path = outcome.files["replay.html"]
    assert page_path == tmp_path / "run" / "replay.html"
    text = page_path.read_text(encoding="utf-8")
    assert "© OpenStreetMap contributors" in text and "data:image/png;base64," in text
    assert page_path.stat().st_size < 3e6
    data = json.loads(re.search(r'type="application/json">(.*?)</script>', text, re.S).group(1))
    assert data["vt"] is not None and data["n"] == 3
    report = (tmp_path / "run" / "report.html").read_text(encoding="utf-8")
    assert '<a href="replay.html">' in report and 'id="table-per_vehicle"' in report
    p = open_page(page_path)
    assert p.page.evaluate("usvswarmReplay.frames") == len(outcome.result.t)
    assert p.page.inner_text("#credit").startswith("Map data © OpenStreetMap contributors")
    _assert_clean(p)


def test_open_water_1000_page_is_small_and_plays_at_20_fps(open_water_1000, open_page):
    page_path, info = open_water_1000
    size_mb = page_path.stat().st_size / 1e6
    print(f"\nopen-water-1000: {info['n']} USVs, {info['samples']} samples, run "
          f"{info['run_s']:.1f} s, page {info['page_s']:.1f} s, {size_mb:.1f} MB")
    assert size_mb < 30.0
    p = open_page(page_path)
    page = p.page
    assert page.evaluate("usvswarmReplay.n") == 1000
    res = page.evaluate("""async () => {
        const R = window.usvswarmReplay;
        R.setTime(R.t0); R.setSpeed(50); R.play();
        await new Promise((r) => setTimeout(r, 500));
        const t0 = R.time, d0 = R.drawn, start = performance.now();
        let n = 0;
        await new Promise((res) => {
            function f(now) { n++; if (now - start < 4000) requestAnimationFrame(f); else res(); }
            requestAnimationFrame(f);
        });
        const el = (performance.now() - start) / 1000;
        return {fps: n / el, drawn: (R.drawn - d0) / el, advanced: R.time - t0, playing: R.playing};
    }""")
    print(f"open-water-1000 replay: {res['fps']:.1f} fps (animation frames), "
          f"{res['drawn']:.1f} frames drawn per second")
    with open(os.environ.get("USVSWARM_REPLAY_FPS_LOG", os.devnull), "a") as fh:
        fh.write(f"{size_mb:.2f} MB {res['fps']:.1f} fps {res['drawn']:.1f} drawn/s\n")
    assert res["advanced"] > 50.0  # it played
    assert res["fps"] >= 20.0, res
    assert res["drawn"] >= 20.0, res  # every animation frame drew a new instant
    page.evaluate("usvswarmReplay.pause()")
    x, y = page.evaluate("usvswarmReplay.vehicleClient(500)")
    page.mouse.move(x, y)
    page.wait_for_timeout(100)
    assert page.inner_text("#tooltip").startswith("USV ")
    _assert_clean(p)


@pytest.mark.parametrize("samples", [1, 3])
def test_minimal_run_folder_one_vehicle_no_map(tmp_path, open_page, samples):
    """Only trajectories.csv (one vehicle, no map, path, scenario or metrics): still a page."""
    from usvswarm.outputs import write_replay

    rows = "\n".join(f"{k}.0,0,{10.0 * k},5.0" for k in range(samples))
    (tmp_path / "trajectories.csv").write_text("t,vehicle,x_m,y_m\n" + rows + "\n")
    p = open_page(write_replay(tmp_path))
    page = p.page
    assert page.evaluate("usvswarmReplay.n") == 1
    assert not page.is_visible("#credit")
    page.click("#play")
    page.keyboard.press("ArrowRight")
    page.evaluate("usvswarmReplay.setTime(0)")
    x, y = page.evaluate("usvswarmReplay.vehicleClient(0)")
    page.mouse.move(x, y)
    page.wait_for_timeout(100)
    text = page.inner_text("#tooltip")
    assert "USV 0" in text and "speed n/a" in text and "nearest neighbour n/a" in text
    page.mouse.click(640, 820)  # the strip, whatever it holds
    page.wait_for_timeout(100)
    _assert_clean(p)
