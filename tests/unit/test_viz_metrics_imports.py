"""metrics derives, viz draws: viz never imports metrics (at any level), no cycle between
metrics, sim.result and viz, counting imports inside functions too (issue 9 items 4-5)."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "usvswarm"


def _module_name(f: Path) -> str:
    parts = f.relative_to(SRC.parent).with_suffix("").parts
    name = ".".join(parts)
    return name[: -len(".__init__")] if name.endswith(".__init__") else name


def _all_imports(f: Path):
    """Every imported module name, module-level and inside functions."""
    for node in ast.walk(ast.parse(f.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module
            for a in node.names:  # "from usvswarm.viz import figures" imports a module too
                yield f"{node.module}.{a.name}"


def _graph(prefixes):
    mods = {_module_name(f): f for f in SRC.rglob("*.py")}
    graph = {}
    for name, f in mods.items():
        if not name.startswith(prefixes):
            continue
        deps = set()
        for imp in _all_imports(f):
            # importing a.b.c runs a/__init__, a.b/__init__ and a.b.c
            parts = imp.split(".")
            for k in range(2, len(parts) + 1):
                target = ".".join(parts[:k])
                # a package's own __init__ is already running when its modules import each other
                ancestor = name.startswith(target + ".")
                if target in mods and target != name and not ancestor and target.startswith(prefixes):
                    deps.add(target)
        graph[name] = deps
    return graph


def _find_cycle(graph):
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


PREFIXES = ("usvswarm.metrics", "usvswarm.sim.result", "usvswarm.viz")


def test_viz_never_imports_metrics_at_any_level():
    for f in (SRC / "viz").rglob("*.py"):
        bad = [m for m in _all_imports(f) if m.startswith("usvswarm.metrics")]
        assert not bad, f"{_module_name(f)} imports {bad}"


def test_no_cycle_between_metrics_results_and_viz():
    assert _find_cycle(_graph(PREFIXES)) is None


def test_the_cycle_finder_finds_an_injected_cycle():
    # the cycle of issue 9: metrics -> sim.result -> (result.plot) viz -> metrics
    graph = _graph(PREFIXES)
    assert "usvswarm.viz.tracks" in graph["usvswarm.sim.result"]
    graph["usvswarm.metrics"] = graph["usvswarm.metrics"] | {"usvswarm.sim.result"}
    graph["usvswarm.viz.tracks"] = graph["usvswarm.viz.tracks"] | {"usvswarm.metrics"}
    cycle = _find_cycle(graph)
    assert cycle is not None and {"usvswarm.metrics", "usvswarm.sim.result",
                                  "usvswarm.viz.tracks"} <= set(cycle)
