"""Browser fixtures: the system Chromium (Debian package ``chromium``) driven by playwright.

Never a browser download (no ``playwright install``): playwright launches
``shutil.which("chromium")``. Without Chromium or playwright the browser tests skip, except
on CI (``CI=true``), where they fail: CI must not pass by skipping them.
Pages are opened from disk (``file://``) with every other request aborted and recorded.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pytest


def _on_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def _missing(what: str):
    if _on_ci():
        pytest.fail(f"{what} (CI=true: the browser tests must run, not skip)")
    pytest.skip(what)


def chromium_executable() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def browser():
    """Chromium for one test module: stopped before other folders' tests (asyncio, Dask)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (pip install '.[test]')")
    exe = chromium_executable()
    if exe is None:
        _missing("no chromium on PATH (apt-get install -y chromium)")
    args = ["--no-sandbox"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    pw = sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=exe, headless=True, args=args)
    except Exception as exc:  # noqa: BLE001 - a broken browser install is a missing browser
        pw.stop()
        _missing(f"chromium at {exe} does not start: {exc}".splitlines()[0])
    yield b
    b.close()
    pw.stop()


class OpenedPage:
    """A page opened from disk with the network cut off; what it logged and requested."""

    def __init__(self, browser, path: Path, viewport=(1280, 860)):
        self.context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.blocked: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.route("**/*", self._route)
        self.url = Path(path).resolve().as_uri()
        self.page.goto(self.url)
        self.page.wait_for_function("window.usvswarmReplay !== undefined", timeout=60_000)
        self.page.wait_for_timeout(150)

    def _route(self, route):
        url = route.request.url
        self.requests.append(url)
        if url.startswith("file:"):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def canvas_url(self, selector="#view") -> str:
        return self.page.evaluate(f"document.querySelector({selector!r}).toDataURL()")

    def close(self):
        self.context.close()


@pytest.fixture
def open_page(browser):
    opened: list[OpenedPage] = []

    def _open(path, **kw) -> OpenedPage:
        p = OpenedPage(browser, path, **kw)
        opened.append(p)
        return p

    yield _open
    for p in opened:
        p.close()


# ----------------------------------------------------------------------------------------
# a synthetic run folder in the documented run-folder formats (docs/INTERFACES.md)
def write_run_folder(root: Path, *, n=5, samples=400, dt_s=1.0, lost=(1, 150.0), ships=True,
                     land=True, visibility_m=60.0, land_mask=None, resolution_m=2.0) -> dict:
    """A run folder: vehicles in line abreast along a straight path east, one lost at
    ``lost[1]`` s, a strip of land to the north, and (``ships``) one ship crossing."""
    root.mkdir(parents=True, exist_ok=True)
    res, H, W = resolution_m, 200, 400  # 800 m x 400 m at 2 m
    mask = np.zeros((H, W), bool)
    if land:
        mask[:30, :] = True  # north edge: land above y = 340 m
    if land_mask is not None:
        mask = np.asarray(land_mask, bool)
        H, W = mask.shape
    np.save(root / "map.npy", mask)
    t = np.arange(samples) * dt_s
    ys = 150.0 + 12.0 * np.arange(n)
    lost_v, lost_t = lost if lost else (-1, math.inf)
    tt, ii = np.repeat(t, n), np.tile(np.arange(n), samples)
    gone = (ii == lost_v) & (tt >= lost_t)
    moving = (~gone).astype(float)
    df = pd.DataFrame({"t": tt, "vehicle": ii, "x_m": np.where(gone, 100.0 + lost_t, 100.0 + tt),
                       "y_m": ys[ii], "heading_rad": 0.0, "speed_mps": moving,
                       "speed_ref_mps": 1.0, "heading_ref_rad": 0.0, "vx_ground_mps": moving,
                       "vy_ground_mps": 0.0, "active": ~gone, "shore_active": False})
    # pyarrow writes millions of rows in a second (booleans as true/false, as pandas reads)
    pacsv.write_csv(pa.Table.from_pandas(df, preserve_index=False), root / "trajectories.csv")
    s = np.arange(0.0, 601.0, 1.0)
    path = np.column_stack([s, 100.0 + s, np.full_like(s, ys.mean()), np.zeros_like(s),
                            np.zeros_like(s)])
    (root / "path.csv").write_text("s_m,x_m,y_m,psi_rad,kappa_1pm\n" + "\n".join(
        ",".join(f"{v:.4f}" for v in r) for r in path) + "\n")
    (root / "plan.json").write_text(json.dumps({
        "waypoints_m": [[100.0, float(ys.mean())], [700.0, float(ys.mean())]],
        "safety_m": 10.0, "path_length_m": 600.0,
        "map": {"name": "synthetic", "resolution_m": res, "shape": [H, W],
                "attribution": "© OpenStreetMap contributors (ODbL)", "georef": None}}))
    (root / "metrics.json").write_text(json.dumps({"arrived": True, "n_vehicles": n,
                                                   "min_separation_m": 12.0}))
    scen = (f'name = "synthetic"\n[swarm]\nvisibility_m = {visibility_m}\neta_m = 3.0\n'
            "[outputs]\ncollision_m = 2.0\n")
    if ships:
        scen += ('[[traffic.ships]]\nname = "ferry"\nlength_m = 30.0\nbeam_m = 10.0\n'
                 'speed_mps = 2.0\n')
        ts = np.arange(0.0, samples * dt_s, 5.0)
        sy = 20.0 + 1.0 * ts  # northbound at 1 m/s through the swarm's lane
        (root / "ships.csv").write_text("t,ship,x_m,y_m,course_rad,speed_mps\n" + "\n".join(
            f"{a:.3f},ferry,400.0,{b:.3f},{math.pi / 2:.6f},1.0" for a, b in zip(ts, sy)) + "\n")
    (root / "scenario.toml").write_text(scen)
    tomllib.loads(scen)  # the fixture itself must be valid TOML
    return {"t": t, "ys": ys, "n": n, "lost": lost}


@pytest.fixture(scope="session")
def run_folder():
    """``write_run_folder`` as a fixture (for tests in this folder)."""
    return write_run_folder


@pytest.fixture(scope="session")
def synthetic_run(tmp_path_factory):
    from usvswarm.outputs import write_replay

    root = tmp_path_factory.mktemp("synthetic-run")
    info = write_run_folder(root)
    vt_s = np.clip(info["t"] * 1.0 + 5.0, 0, 600)
    write_replay(root, vt_s=vt_s)
    return root, info


@pytest.fixture(scope="session")
def open_water_1000(tmp_path_factory):
    """The built-in ``open-water-1000`` scenario run once per session (replay page only)."""
    import dataclasses
    import time

    from usvswarm.outputs import write_replay
    from usvswarm.pipeline import run_scenario
    from usvswarm.scenario import load_scenario

    sc = load_scenario("open-water-1000")
    sc = sc.replace(outputs=dataclasses.replace(sc.outputs, figures=False, report=False,
                                                export=False, animate=False))
    out = tmp_path_factory.mktemp("open-water-1000")
    t0 = time.perf_counter()
    outcome = run_scenario(sc, out, overwrite=True)
    t1 = time.perf_counter()
    page = write_replay(out, vt_s=outcome.result.vt_s)
    t2 = time.perf_counter()
    return page, {"run_s": t1 - t0, "page_s": t2 - t1, "n": outcome.result.n_vehicles,
                  "samples": len(outcome.result.t)}
