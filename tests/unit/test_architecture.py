"""The dependency direction of ARCHITECTURE.md, held by walking the imports."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "usvswarm"

# module prefix -> package prefixes it must not import (at any level)
FORBIDDEN = {
    "usvswarm.errors": ["usvswarm."],
    "usvswarm.geometry": ["usvswarm."],
    "usvswarm.maps": ["usvswarm.planning", "usvswarm.guidance", "usvswarm.sim", "usvswarm.viz",
                      "usvswarm.cli", "usvswarm.pipeline", "usvswarm.vehicles"],
    "usvswarm.planning": ["usvswarm.guidance", "usvswarm.sim", "usvswarm.cli", "usvswarm.pipeline",
                          "usvswarm.vehicles"],
    "usvswarm.vehicles": ["usvswarm.maps", "usvswarm.planning", "usvswarm.guidance",
                          "usvswarm.sim", "usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline"],
    "usvswarm.environment": ["usvswarm.planning", "usvswarm.guidance", "usvswarm.sim",
                             "usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline"],
    "usvswarm.guidance": ["usvswarm.sim", "usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline"],
    "usvswarm.sim": ["usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline"],
    "usvswarm.metrics": ["usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline"],
    "usvswarm.scenario": ["usvswarm.sim", "usvswarm.viz", "usvswarm.cli", "usvswarm.pipeline",
                          "usvswarm.maps", "usvswarm.planning"],
    "usvswarm.viz": ["usvswarm.cli", "usvswarm.pipeline"],
}


def _modules():
    for f in SRC.rglob("*.py"):
        rel = f.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts)
        if name.endswith(".__init__"):
            name = name[: -len(".__init__")]
        yield name, f


def _module_level_nodes(tree):
    """Every node outside function bodies (lazy imports inside functions are allowed)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        stack.extend(ast.iter_child_nodes(node))


def _imports(path: Path, module_level_only: bool = True):
    tree = ast.parse(path.read_text())
    nodes = _module_level_nodes(tree) if module_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


@pytest.mark.parametrize("name,path", list(_modules()), ids=lambda v: str(v))
def test_dependency_direction(name, path):
    rules = [bad for prefix, bad in FORBIDDEN.items() if name == prefix or name.startswith(prefix + ".")]
    for imported in _imports(path):
        for bad_list in rules:
            for bad in bad_list:
                if imported.startswith(bad) and not imported.startswith(name):
                    pytest.fail(f"{name} imports {imported} (forbidden by ARCHITECTURE.md)")


def test_nothing_imports_cli():
    for name, path in _modules():
        if name == "usvswarm.cli":
            continue
        assert "usvswarm.cli" not in set(_imports(path, module_level_only=False)), name


def test_import_is_light():
    import subprocess
    import sys

    code = "import sys, usvswarm; print(any(m in sys.modules for m in ('matplotlib', 'dask', 'rasterio', 'numba')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
