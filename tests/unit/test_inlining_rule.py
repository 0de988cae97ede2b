"""The inlining rule of docs/ARCHITECTURE.md, held by reading every numba decorator.

``inline="always"`` inlines a kernel into its caller in numba's own IR, before type
inference: the only way a ``prange`` in it runs on threads inside a ``parallel=True``
entry point, but the caller is then typed with the whole inlined body, every time, and the
first run after an install waits for it (numba's front end, not LLVM, took most of a
2-minute first ``usvswarm demo`` when every helper was inlined so). Any other helper meant
to be inlined is ``forceinline=True``: compiled once per signature, cached, and inlined by
LLVM, so the machine code is the same, with its error model named (a separately
compiled helper would otherwise take that of whichever caller compiles it first, which
numba's cache key does not hold). The rule: a function marked ``inline="always"``
has a ``prange`` in its body or calls a function that needs one (transitively); a
function with a ``prange`` is never ``forceinline=True`` (LLVM cannot make its loop
parallel). A synthetic module shows the checker catches each mistake.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "usvswarm"


def _decorator_kind(node: ast.FunctionDef) -> str | None:
    """"ir" (inline="always"), "llvm" (forceinline=True with an error model), "llvm?"
    (forceinline=True without one) or None."""
    for d in node.decorator_list:
        kws = {kw.arg: getattr(kw.value, "value", None)
               for kw in (d.keywords if isinstance(d, ast.Call) else ())}
        if kws.get("inline") == "always":
            return "ir"
        if kws.get("forceinline") is True:
            return "llvm" if "error_model" in kws else "llvm?"
    return None


def _code(node: ast.FunctionDef) -> list[ast.stmt]:
    """The body without its docstring (which may name ``prange``)."""
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return body


def inlining_violations(files) -> list[str]:
    """Where the rule is broken, as 'path:line name: why'."""
    funcs = {}  # name -> [(path, node, kind, has prange, names called)]
    for path in files:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef):
                continue
            nodes = [n for s in _code(node) for n in ast.walk(s)]
            has_prange = any(isinstance(n, ast.Attribute) and n.attr == "prange"
                             or isinstance(n, ast.Name) and n.id == "prange" for n in nodes)
            called = {n.func.id if isinstance(n.func, ast.Name) else n.func.attr
                      for n in nodes if isinstance(n, ast.Call)
                      and isinstance(n.func, (ast.Name, ast.Attribute))}
            funcs.setdefault(node.name, []).append(
                (path, node, _decorator_kind(node), has_prange, called))
    needs = {name for name, defs in funcs.items() if any(d[3] for d in defs)}
    grown = True
    while grown:  # ... and whatever calls one of them
        grown = False
        for name, defs in funcs.items():
            if name not in needs and any(c in needs for d in defs for c in d[4]):
                needs.add(name)
                grown = True
    out = []
    for name, defs in funcs.items():
        for path, node, kind, has_prange, _ in defs:
            where = f"{path}:{node.lineno} {name}"
            if kind == "ir" and name not in needs:
                out.append(f"{where}: inline=\"always\" without a prange to carry "
                           "(use forceinline=True)")
            if kind == "llvm?":
                out.append(f"{where}: forceinline=True without an error_model (it would "
                           "take the first caller's, and numba's cache key does not hold it)")
            if kind in ("llvm", "llvm?") and has_prange:
                out.append(f"{where}: forceinline=True on a prange kernel (its loop would "
                           "not thread; use inline=\"always\")")
    return out


def test_package_follows_the_inlining_rule():
    files = sorted(SRC.rglob("*.py"))
    assert len(files) > 50
    assert inlining_violations(files) == []


def test_checker_catches_each_mistake(tmp_path):
    mod = tmp_path / "m.py"
    mod.write_text(
        "import numba\n"
        "@numba.njit(inline=\"always\")\n"
        "def helper(x):\n"
        "    '''no prange here, though the docstring says prange'''\n"
        "    return x + 1\n"
        "@numba.njit(forceinline=True, error_model=\"numpy\")\n"
        "def loop(a):\n"
        "    for i in numba.prange(a.shape[0]):\n"
        "        a[i] = helper(a[i])\n"
        "@numba.njit(inline=\"always\")\n"
        "def caller(a):\n"
        "    loop(a)\n"
        "@numba.njit(forceinline=True)\n"
        "def plain(x):\n"
        "    return x / 2.0\n",
        encoding="utf-8")
    found = inlining_violations([mod])
    assert len(found) == 3, found
    assert any("helper" in f and "forceinline=True)" in f for f in found)
    assert any("loop" in f and "would not thread" in f for f in found)
    assert any("plain" in f and "without an error_model" in f for f in found)
