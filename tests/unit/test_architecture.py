"""The import rules of docs/ARCHITECTURE.md, held by walking every import statement.

Every ``import x`` / ``from x import y`` in ``src/usvswarm`` is read with ``ast`` -- at module
level, inside functions and methods, under ``if``/``try`` (relative imports resolved) -- into
a graph of modules. The graph must have no cycle, and every edge between two packages must be
one the rules below allow. A synthetic package in ``tmp_path`` shows the checker catches an
injected cycle and a forbidden edge.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PKG = "usvswarm"

# ------------------------------------------------------------------ the rules, as data
#: The units of the house: the first name below ``usvswarm`` (a package or a module).
#: unit -> the units it may import (any level). Its own unit is always allowed; the standard
#: library and third-party packages are not governed here (see test_light_imports).
#: Layers, bottom up: foundation (errors, geometry, validate, memory, fileio, config, data)
#: -> params -> maps -> planning / environment / vehicles / sensing / traffic -> guidance ->
#: sim -> metrics -> export / viz -> scenario (data only, beside params) -> pipeline -> sweep
#: -> cli.
FOUNDATION = {"errors", "geometry", "validate", "memory", "numerics"}
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "geometry": set(),
    "numerics": set(),
    "validate": {"errors"},
    "memory": set(),
    "fileio": {"errors"},
    "config": {"errors"},
    "data": set(),
    "params": {"errors", "validate"},
    "maps": FOUNDATION | {"fileio", "params", "data"},
    "planning": FOUNDATION | {"params", "maps"},
    "environment": FOUNDATION | {"params"},
    "vehicles": FOUNDATION | {"params"},
    "sensing": FOUNDATION | {"params"},
    "traffic": FOUNDATION | {"params", "maps", "planning", "environment", "vehicles"},
    "guidance": FOUNDATION | {"params", "maps", "planning", "environment", "sensing",
                              "traffic"},
    "sim": FOUNDATION | {"params", "maps", "planning", "environment", "vehicles", "sensing",
                         "traffic", "guidance", "viz"},
    "metrics": FOUNDATION | {"params", "maps", "planning", "environment", "sim", "traffic"},
    "scenario": FOUNDATION | {"config", "params", "data"},
    "export": FOUNDATION | {"fileio", "config", "params", "maps", "planning", "sim", "metrics",
                            "scenario"},
    "viz": FOUNDATION | {"fileio", "config", "params", "maps", "planning", "environment",
                         "sim", "metrics", "scenario", "export", "traffic"},
    "pipeline": FOUNDATION | {"fileio", "config", "params", "data", "maps", "planning",
                              "environment", "vehicles", "sensing", "traffic", "guidance",
                              "sim", "metrics", "scenario", "export", "viz", "outputs"},
    "sweep": FOUNDATION | {"fileio", "config", "params", "data", "maps", "planning",
                           "environment", "vehicles", "sensing", "traffic", "guidance", "sim",
                           "metrics", "scenario", "export", "viz", "pipeline"},
    # the outputs of a run folder (figures, report, replay, exports), called by pipeline
    "outputs": FOUNDATION | {"fileio", "config", "params", "maps", "planning", "environment",
                             "sim", "metrics", "scenario", "export", "viz", "traffic"},
    # the Imazu benchmark composes runs like a small sweep
    "imazu": FOUNDATION | {"fileio", "config", "params", "data", "maps", "planning",
                           "environment", "vehicles", "sensing", "traffic", "guidance", "sim",
                           "metrics", "scenario", "export", "viz", "pipeline"},
    "cli": FOUNDATION | {"fileio", "config", "params", "data", "maps", "planning",
                         "environment", "vehicles", "sensing", "traffic", "guidance", "sim",
                         "metrics", "scenario", "export", "viz", "pipeline", "sweep",
                         "imazu", "outputs", "__root__"},
    # ``usvswarm/__init__.py``: the public API, resolved lazily by importlib (no statements)
    "__root__": set(),
}
#: edges allowed only inside a function (imported when used, never at module level):
#: the drawing and export back ends of a run, and the sweep's figures.
LAZY_ONLY: set[tuple[str, str]] = {
    ("pipeline", "viz"), ("pipeline", "export"), ("sweep", "viz"), ("sweep", "export"),
    ("imazu", "viz"), ("imazu", "pipeline"), ("cli", "imazu"),
    ("outputs", "viz"), ("outputs", "export"), ("pipeline", "outputs"), ("cli", "outputs"),
    ("cli", "viz"), ("cli", "export"), ("cli", "sweep"), ("cli", "pipeline"),
    ("cli", "sim"), ("cli", "maps"), ("cli", "planning"),
    # SimResult.plot() hands off to viz (STYLE rule 6: results have a .plot() delegating)
    ("sim", "viz"),
}
#: Known violations on this branch, each with who removes it. Ignored by the two tests above;
#: :func:`test_pending_exceptions_still_exist` fails once one is gone, so the list only
#: shrinks. The lead empties it at merge.
PENDING_EDGES: dict[tuple[str, str], str] = {}
#: no module imports these (``cli`` is the top; the root package is the public front)
NOBODY_IMPORTS = {"cli"}


# ------------------------------------------------------------------ the checker
def module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _resolve_relative(module: str | None, level: int, here: str, is_pkg: bool) -> str:
    base = here.split(".") if is_pkg else here.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def iter_imports(path: Path, here: str):
    """(imported module, line, lazy) for every import statement of ``path``: ``lazy`` is
    True inside a function body. ``from a import b`` yields ``a.b`` when that is a module of
    the package (checked later against the known modules), else ``a``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"

    def walk(node, lazy):
        for child in ast.iter_child_nodes(node):
            inner = lazy or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                               ast.Lambda))
            if isinstance(child, ast.Import):
                for a in child.names:
                    yield a.name, child.lineno, lazy, ()
            elif isinstance(child, ast.ImportFrom):
                mod = child.module
                if child.level:
                    mod = _resolve_relative(mod, child.level, here, is_pkg)
                yield mod, child.lineno, lazy, tuple(a.name for a in child.names)
            yield from walk(child, inner)

    yield from walk(tree, False)


def build_graph(root: Path, package: str):
    """Modules of ``package`` under ``root`` and their import edges
    {(importer, imported): [(line, lazy), ...]} (only edges inside the package)."""
    files = {module_name(f, root): f for f in (root / package).rglob("*.py")}
    edges: dict[tuple[str, str], list[tuple[int, bool]]] = {}
    for name, f in files.items():
        for mod, line, lazy, names in iter_imports(f, name):
            if mod != package and not mod.startswith(package + "."):
                continue
            targets = [f"{mod}.{n}" for n in names if f"{mod}.{n}" in files] or [mod]
            for t in targets:
                while t not in files and "." in t:  # `import a.b.c` of a non-module name
                    t = t.rsplit(".", 1)[0]
                if t != name:
                    edges.setdefault((name, t), []).append((line, lazy))
    return files, edges


def find_cycles(nodes, edges) -> list[list[str]]:
    """Every strongly connected component of more than one module, as one cycle through it
    (Tarjan, iterative)."""
    succ: dict[str, list[str]] = {n: [] for n in nodes}
    for a, b in edges:
        succ.setdefault(a, []).append(b)
        succ.setdefault(b, [])
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    sccs: list[list[str]] = []
    counter = 0
    for start in sorted(succ):
        if start in index:
            continue
        work = [(start, iter(sorted(succ[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(succ[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        sccs.append(sorted(comp))
    return [_cycle_in(c, succ) for c in sccs]


def _cycle_in(comp: list[str], succ) -> list[str]:
    """One cycle a -> ... -> a inside the strongly connected ``comp`` (breadth-first)."""
    inside = set(comp)
    start = comp[0]
    prev = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in succ[v]:
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if w in inside and w not in prev:
                prev[w] = v
                queue.append(w)
    return comp  # pragma: no cover - a strongly connected component always has one


def unit_of(module: str, package: str = PKG) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__root__"


def rule_violations(edges, allowed=ALLOWED, lazy_only=LAZY_ONLY, package=PKG) -> list[str]:
    out = []
    for (a, b), where in sorted(edges.items()):
        ua, ub = unit_of(a, package), unit_of(b, package)
        if ua == ub or ub == "__root__":  # the root package is a lazy front: no statements
            continue
        line, lazy = where[0]
        if ua not in allowed:
            out.append(f"{a} is in no documented layer (add '{ua}' to ARCHITECTURE.md and "
                       "this test)")
            continue
        if ub in NOBODY_IMPORTS:
            out.append(f"{a}:{line} imports {b}: nothing imports {ub}")
        elif ub not in allowed[ua]:
            out.append(f"{a}:{line} imports {b}: {ua} may not import {ub}")
        elif (ua, ub) in lazy_only:
            eager = [ln for ln, lz in where if not lz]
            if eager:
                out.append(f"{a}:{eager[0]} imports {b} at module level: {ua} imports {ub} "
                           "only inside functions")
    return out


# ------------------------------------------------------------------ the tests
@pytest.fixture(scope="module")
def graph():
    return build_graph(SRC, PKG)


def test_walker_sees_function_level_and_relative_imports(graph):
    files, edges = graph
    # a function-level import (pipeline composes the simulation lazily)
    assert ("usvswarm.pipeline", "usvswarm.sim.engine") in edges
    assert any(lazy for _, lazy in edges[("usvswarm.pipeline", "usvswarm.sim.engine")])
    assert len(files) > 30 and len(edges) > 50


def _without_pending(edges):
    return {e: w for e, w in edges.items() if e not in PENDING_EDGES}


def test_no_import_cycles(graph):
    files, edges = graph
    edges = _without_pending(edges)
    cycles = find_cycles(files, edges)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_imports_follow_the_documented_direction(graph):
    _, edges = graph
    bad = rule_violations(_without_pending(edges))
    assert not bad, "imports against docs/ARCHITECTURE.md:\n" + "\n".join(bad)


#: the numba-free layer: third-party packages its modules may import (besides the stdlib)
LIGHT_UNITS = {"params": {"numpy"}, "scenario": {"tomli_w"}, "config": set(),
               "errors": set(), "geometry": {"numpy"}, "memory": set()}


def test_parameter_layer_imports_only_stdlib_and_numpy(graph):
    files, _ = graph
    bad = []
    for name, f in sorted(files.items()):
        unit = unit_of(name)
        if unit not in LIGHT_UNITS:
            continue
        for mod, line, _, _ in iter_imports(f, name):
            top = mod.split(".")[0]
            if top == PKG or top in sys.stdlib_module_names or top in LIGHT_UNITS[unit]:
                continue
            bad.append(f"{name}:{line} imports {mod}")
    assert not bad, "the parameter layer must stay numba-free:\n" + "\n".join(bad)


def test_pending_exceptions_still_exist(graph):
    _, edges = graph
    gone = [f"{a} -> {b} ({who})" for (a, b), who in PENDING_EDGES.items() if (a, b) not in edges]
    assert not gone, "fixed: remove from PENDING_EDGES: " + "; ".join(gone)


def test_every_unit_is_documented(graph):
    files, _ = graph
    units = {unit_of(m) for m in files}
    assert units <= set(ALLOWED), sorted(units - set(ALLOWED))
    doc = (SRC.parent / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    for u in sorted(units - {"__root__"}):
        assert f"`{u}" in doc, f"docs/ARCHITECTURE.md does not mention `{u}`"


def _fake_package(root: Path, files: dict[str, str]):
    """Write the synthetic package ``fake`` (relative path -> source) and build its graph."""
    for rel, text in {"__init__.py": "", **files}.items():
        p = root / "fake" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    return build_graph(root, "fake")


def test_checker_catches_an_injected_cycle(tmp_path):
    """A function-level import closing a loop through a relative import is a cycle."""
    files, edges = _fake_package(tmp_path, {
        "a.py": "from fake.b import g\n\ndef f():\n    return g()\n",
        "b.py": "def g():\n    from . import c\n    return c.h()\n",
        "c.py": "import os\n\ndef h():\n    import fake.a\n    return 1\n",
        "d.py": "from fake import a\n",
    })
    cycles = find_cycles(files, edges)
    assert len(cycles) == 1
    cyc = cycles[0]
    assert cyc[0] == cyc[-1] and set(cyc) == {"fake.a", "fake.b", "fake.c"}
    # without the function-level import there is none
    files, edges = _fake_package(tmp_path, {"c.py": "def h():\n    return 1\n"})
    assert find_cycles(files, edges) == []


def test_checker_catches_a_forbidden_and_an_eager_import(tmp_path):
    _, edges = _fake_package(tmp_path, {
        "low/__init__.py": "", "low/k.py": "from ..high import x\n", "high.py": "x = 1\n",
        "top.py": "import fake.high\n",
    })
    rules = {"low": set(), "high": set(), "top": {"high"}}
    bad = rule_violations(edges, rules, {("top", "high")}, package="fake")
    assert any("fake.low.k:1 imports fake.high: low may not import high" in b for b in bad)
    assert any("fake.top:1 imports fake.high at module level" in b for b in bad)


def test_light_imports():
    """Loading a scenario, the CLI, ``usvswarm --help`` and ``scenario show`` compile and
    load no kernel and no heavy back end (fresh interpreter)."""
    heavy = ("numba", "matplotlib", "dask", "distributed", "pyogrio", "rasterio")
    code = ("import sys, contextlib, io\n"
            "import usvswarm.scenario, usvswarm.cli as c\n"
            "usvswarm.scenario.load_scenario('portsmouth')\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n        c.main(['--help'])\n    except SystemExit:\n        pass\n"
            "    c.main(['scenario', 'show', 'portsmouth'])\n"
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=_env())
    assert out.stdout.strip() == "", f"loaded: {out.stdout.strip()}"


def test_import_usvswarm_is_light():
    code = ("import sys, usvswarm; print(any(m in sys.modules for m in "
            "('matplotlib', 'dask', 'rasterio', 'numba', 'scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=_env())
    assert out.stdout.strip() == "False"


def _env():
    import os

    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    return env
