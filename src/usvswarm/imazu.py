"""The Imazu (1987) benchmark: 22 encounters of one, two and three ships, for the swarm.

Geometry as detailed by Sawada et al. (2021, J. Mar. Sci. Technol.): own vessel (the
swarm) heading north (0 deg); every ship is back-traced from ONE common CPA point and time,
``p0 = p_cpa - V [sin psi, cos psi] TCPA`` (east, north). Target headings (deg, clockwise
from north) as in MarWaltz/TUD_RL ``MMG_Imazu.py`` (we follow it; the NTNU colav-simulator
``imazu08.yaml`` has the second ship of case 8 at 90 deg); ``s`` marks a slower ship being
overtaken.

Scaled to USVs: the swarm runs at its cruise speed u* = 1 m/s on open water along a
straight 1200 m path due north, starting at speed; ships are 20 m x 5 m workboats at
``SHIP_SPEED_FACTOR`` x u* (1.0: the equal speeds of Imazu's set), overtaken ones at
``SLOW_FACTOR`` x u* (0.5); CPA point 400 m ahead of the swarm's start (TCPA 400 s). Each
case runs with COLREGs on and with the paper's law (``colregs = false``: ships ignored).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from usvswarm.errors import ScenarioError

#: ship headings per case, deg clockwise from north; "s" = slower (being overtaken)
IMAZU_CASES = {
    1: ("180",), 2: ("270",), 3: ("0s",), 4: ("45",),
    5: ("180", "270"), 6: ("350", "315"), 7: ("0s", "315"), 8: ("180", "270"),
    9: ("330", "270"), 10: ("270", "15"), 11: ("90", "330"),
    12: ("180", "315", "350"), 13: ("180", "10", "45"), 14: ("350", "315", "270"),
    15: ("0s", "315", "270"), 16: ("45", "90", "270"), 17: ("0s", "10", "315"),
    18: ("225", "345", "330"), 19: ("15", "345", "225"), 20: ("0s", "345", "270"),
    21: ("345", "15", "270"), 22: ("0s", "315", "270"),
}
SHIP_SPEED_FACTOR = 1.0
SLOW_FACTOR = 0.5
SHIP_LENGTH_M = 20.0
SHIP_BEAM_M = 5.0
TCPA_S = 400.0
MAP_SIZE_M = 2000.0
ROUTE_M = 1200.0


def parse_cases(text: str) -> list[int]:
    """'1-22', '3', '1,4,7-9' -> sorted case numbers (ScenarioError naming --cases)."""
    out = set()
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
            else:
                a = b = int(part)
        except ValueError:
            raise ScenarioError(f"--cases {text!r}: expected numbers like 1-22 or 1,4,7-9") from None
        if not (1 <= a <= b <= 22):
            raise ScenarioError(f"--cases {text!r}: cases are 1 to 22")
        out.update(range(a, b + 1))
    return sorted(out)


def case_scenario(case: int, n_vehicles: int = 3, colregs: bool = True):
    """The :class:`usvswarm.scenario.Scenario` of Imazu case ``case``."""
    from usvswarm.params.traffic import ShipSpec, TrafficSection
    from usvswarm.scenario import Scenario

    base = Scenario().with_vehicles(n_vehicles)
    res = 4.0
    size = int(MAP_SIZE_M / res)
    u = 1.0
    x0, y0 = MAP_SIZE_M / 2, 300.0
    p_cpa = np.array([x0, y0 + u * TCPA_S])
    ships = []
    for j, h in enumerate(IMAZU_CASES[case]):
        slow = h.endswith("s")
        psi = math.radians(float(h.rstrip("s")))
        v = u * (SLOW_FACTOR if slow else SHIP_SPEED_FACTOR)
        p0 = p_cpa - v * TCPA_S * np.array([math.sin(psi), math.cos(psi)])
        ships.append(ShipSpec(name=f"ship{j + 1}-{h}", length_m=SHIP_LENGTH_M, beam_m=SHIP_BEAM_M,
                              speed_mps=v, start_m=(float(p0[0]), float(p0[1])),
                              course_deg=float(h.rstrip("s"))))
    sc = base.replace(
        name=f"imazu-{case:02d}",
        description=f"Imazu (1987) case {case}: ships at {', '.join(IMAZU_CASES[case])} deg",
        map=dataclasses.replace(base.map, source="open-water", resolution_m=res, size_px=(size, size)),
        path=dataclasses.replace(base.path, waypoints_m=((x0, y0), (x0, y0 + ROUTE_M / 2),
                                                         (x0, y0 + ROUTE_M)), waypoints_px=None),
        guidance=dataclasses.replace(base.guidance, speed_mps=u),
        initial=dataclasses.replace(base.initial, speed_mps=u, offset_m=(0.0, 0.0), jitter_m=0.0),
        sim=dataclasses.replace(base.sim, t_max_s=ROUTE_M / u + 400.0),
        outputs=dataclasses.replace(base.outputs, figures=False, report=False, export=False,
                                    animate=False),
        traffic=TrafficSection(colregs=colregs, ships=tuple(ships)),
    )
    return sc


def run_case(case: int, n_vehicles: int, colregs: bool):
    """(metrics, RunOutcome) of one case (nothing written)."""
    from usvswarm.pipeline import run_scenario

    out = run_scenario(case_scenario(case, n_vehicles, colregs), "imazu", write=False)
    return out.metrics, out


def _summary(m: dict) -> dict:
    types = sorted({e["type"] for s in m["ships"] for e in s["encounters"]} - {"none"})
    return {"types": "+".join(types) if types else "none",
            "min_distance_m": m["min_ship_distance_m"],
            "compliant": all(s["compliant"] for s in m["ships"]),
            "collisions": int(m["ship_collisions"]),
            "arrived": bool(m["arrived"])}


def run_imazu(n_vehicles: int = 3, cases=range(1, 23), out_dir=None, echo=print) -> list[dict]:
    """Run the cases with COLREGs on and off; print the table; write imazu.csv / imazu.html."""
    rows, figs = [], []
    echo(f"Imazu (1987) cases, swarm of {n_vehicles} USVs (COLREGs on | paper's law)")
    head = (f"{'case':>4} {'encounters':<34} {'min d on':>8} {'compl':>5} {'coll':>4} | "
            f"{'min d off':>9} {'compl':>5} {'coll':>4}")
    echo(head)
    for c in cases:
        m_on, o_on = run_case(c, n_vehicles, True)
        m_off, o_off = run_case(c, n_vehicles, False)
        a, b = _summary(m_on), _summary(m_off)
        row = {"case": c, "ships": " ".join(IMAZU_CASES[c]), "encounters": a["types"],
               "min_distance_on_m": a["min_distance_m"], "compliant_on": a["compliant"],
               "collisions_on": a["collisions"], "arrived_on": a["arrived"],
               "min_distance_off_m": b["min_distance_m"], "compliant_off": b["compliant"],
               "collisions_off": b["collisions"], "arrived_off": b["arrived"]}
        rows.append(row)
        echo(f"{c:>4} {a['types'][:34]:<34} {a['min_distance_m']:>8.1f} {str(a['compliant']):>5} "
             f"{a['collisions']:>4} | {b['min_distance_m']:>9.1f} {str(b['compliant']):>5} "
             f"{b['collisions']:>4}")
        if out_dir is not None:
            figs.append(_case_png(c, o_on, o_off))
    n = len(rows)
    echo(f"COLREGs on: {sum(r['collisions_on'] > 0 for r in rows)} of {n} cases with a collision, "
         f"{sum(r['compliant_on'] for r in rows)} of {n} compliant; paper's law: "
         f"{sum(r['collisions_off'] > 0 for r in rows)} of {n} with a collision, "
         f"{sum(r['compliant_off'] for r in rows)} compliant")
    if out_dir is not None:
        _write(Path(out_dir), rows, figs, n_vehicles)
    return rows


def _case_png(case, on, off) -> bytes:
    import io

    from usvswarm.viz.canvas import close_figure, new_figure
    from usvswarm.viz.traffic_figures import draw_ships

    fig = new_figure((6.0, 3.0), 80)
    axes = fig.subplots(1, 2)
    for ax, o, title in ((axes[0], on, "COLREGs"), (axes[1], off, "paper's law")):
        r = o.result
        cen = r.centroid
        ax.plot(r.positions[:, :, 0], r.positions[:, :, 1], lw=0.5, color="tab:blue")
        ax.plot(cen[:, 0], cen[:, 1], color="magenta", lw=1.0)
        rec = r.extras["traffic"]
        k = int(np.argmin(np.nanmin(np.hypot(rec.states[:, :, 0] - cen[:, None, 0],
                                             rec.states[:, :, 1] - cen[:, None, 1]), axis=1)))
        draw_ships(ax, r, [k], label=False)
        ax.plot(cen[k, 0], cen[k, 1], "ko", ms=3)
        m = o.metrics
        ax.set_title(f"{title}: min {m['min_ship_distance_m']:.0f} m, "
                     f"{m['ship_collisions']} coll.", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(cen[k, 0] - 350, cen[k, 0] + 350)
        ax.set_ylim(cen[k, 1] - 350, cen[k, 1] + 350)
        ax.tick_params(labelsize=6)
    fig.suptitle(f"Imazu case {case}: ships {', '.join(IMAZU_CASES[case])} deg", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    close_figure(fig)
    return buf.getvalue()


def _write(out: Path, rows, figs, n_vehicles) -> None:
    import base64
    import html

    from usvswarm.fileio import write_text

    out.mkdir(parents=True, exist_ok=True)
    cols = list(rows[0]) if rows else []
    lines = [",".join(cols)]
    for r in rows:
        lines.append(",".join("" if r[c] is None else (f"{r[c]:.3f}" if isinstance(r[c], float)
                                                        else str(r[c])) for c in cols))
    write_text(out / "imazu.csv", "\n".join(lines) + "\n")
    cells = "".join(
        f"<figure><img src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        f"<figcaption>case {r['case']}: {html.escape(r['encounters'])}; COLREGs "
        f"{r['collisions_on']} collisions, compliant {r['compliant_on']}; paper's law "
        f"{r['collisions_off']} collisions</figcaption></figure>" for r, png in zip(rows, figs))
    table = "".join("<tr>" + "".join(f"<td>{html.escape(str(r[c]))}</td>" for c in cols) + "</tr>"
                    for r in rows)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>Imazu benchmark, "
            f"N = {n_vehicles}</title><style>body{{font-family:sans-serif}} figure{{display:"
            f"inline-block;margin:4px}} td,th{{border:1px solid #ccc;padding:2px 4px;"
            f"font-size:12px}}</style></head><body><h1>Imazu (1987) encounters, swarm of "
            f"{n_vehicles} USVs</h1><p>Ships back-traced to a common CPA (Sawada et al. 2021; "
            f"headings of MarWaltz/TUD_RL MMG_Imazu.py), 20 m x 5 m at 1 m/s (overtaken: "
            f"0.5 m/s); swarm at u* = 1 m/s.</p><table><tr>"
            + "".join(f"<th>{c}</th>" for c in cols) + f"</tr>{table}</table>{cells}</body></html>")
    write_text(out / "imazu.html", page)
