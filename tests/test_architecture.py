"""The package's architecture: one-way imports, an isolated continuation engine, documented parameters.

Imports are read with ``ast`` (module level and inside functions alike; ``if TYPE_CHECKING:`` blocks
are annotations only and do not count), so a lazy import cannot hide a cycle.
"""
from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "b1ctrl"

#: Layers from the ground up; a module may import only from its own layer or below.
LAYERS = [
    {"errors", "fileio", "version", "interp", "_interp_nb", "runtime", "dop853"},
    {"continuation"},
    {"aircraft"},
    {"linear"},
    {"laws"},
    {"analysis"},
    {"report"},
    {"sweep"},
    {"paper"},
    {"cli", "__main__", "__init__"},
]


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(node) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(path: Path) -> set[str]:
    """Fully qualified b1ctrl modules imported by ``path`` (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    me = _module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = set()
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_type_checking(node):
            skip.update(id(n) for n in ast.walk(node))
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "b1ctrl")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "b1ctrl":
                continue
            for a in node.names:
                cand = f"{mod}.{a.name}"
                out.add(cand if _exists(cand) else mod)
    return {m for m in out if m != me}


def _exists(mod: str) -> bool:
    p = PKG.parent.joinpath(*mod.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _graph():
    return {_module_name(p): _imports(p) for p in PKG.rglob("*.py")}


def _layer(mod: str) -> int:
    parts = mod.split(".")
    key = parts[1] if len(parts) > 1 else "__init__"
    for i, names in enumerate(LAYERS):
        if key in names:
            return i
    raise AssertionError(f"module {mod} belongs to no layer; add its subpackage to LAYERS")


def test_no_import_cycle():
    graph = _graph()
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if n not in graph:
                continue
            if state.get(n) == 1:
                cyc = stack[stack.index(n):] + [n]
                pytest.fail("import cycle: " + " -> ".join(cyc))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_imports_run_one_way():
    bad = []
    for mod, deps in _graph().items():
        if mod == "b1ctrl":  # the top-level facade re-exports the public names
            continue
        for d in deps:
            if d == "b1ctrl" or _layer(d) > _layer(mod):
                bad.append(f"{mod} imports {d}")
    assert not bad, "upward imports: " + "; ".join(sorted(bad))


def test_continuation_imports_only_errors():
    for mod, deps in _graph().items():
        if mod.startswith("b1ctrl.continuation"):
            outside = {d for d in deps if not d.startswith("b1ctrl.continuation") and d != "b1ctrl.errors"}
            assert not outside, f"{mod} imports {sorted(outside)}"


def test_argparse_only_in_cli():
    for p in PKG.rglob("*.py"):
        if "cli" in p.relative_to(PKG).parts:
            continue
        tree = ast.parse(p.read_text(encoding="utf-8"))
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        assert "argparse" not in names, f"{p.relative_to(PKG)} imports argparse"


PUBLIC_MODULES = ["b1ctrl", "b1ctrl.aircraft", "b1ctrl.linear", "b1ctrl.laws", "b1ctrl.laws.ea", "b1ctrl.continuation",
                  "b1ctrl.analysis", "b1ctrl.report", "b1ctrl.sweep", "b1ctrl.paper",
                  "b1ctrl.cli"]


def _public_callables():
    seen = {}
    for modname in PUBLIC_MODULES:
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                seen[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return sorted(seen.items())


def _documented_parameters(doc: str) -> set[str]:
    """Names listed in the numpydoc ``Parameters`` section (``a, b : type`` lines count each name)."""
    lines = inspect.cleandoc(doc).splitlines()
    out, inside = set(), False
    for i, line in enumerate(lines):
        if line.strip() == "Parameters" and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            inside = True
            continue
        if inside:
            if i + 1 < len(lines) and lines[i + 1].strip() and set(lines[i + 1].strip()) == {"-"} and line.strip():
                break  # next section header
            if line and not line.startswith(" ") and set(line.strip()) != {"-"}:
                head = line.split(" : ")[0]
                for nm in head.split(","):
                    out.add(nm.strip().lstrip("*"))
    return out


@pytest.mark.parametrize("qualname,func", _public_callables(), ids=lambda v: v if isinstance(v, str) else "")
def test_public_function_documents_every_parameter(qualname, func):
    doc = inspect.getdoc(func)
    assert doc, f"{qualname} has no docstring"
    sig = inspect.signature(func)
    params = [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]
    if not params:
        return
    documented = _documented_parameters(doc)
    missing = [p for p in params if p not in documented]
    assert not missing, f"{qualname}: parameters {missing} are not in its numpydoc Parameters section"
