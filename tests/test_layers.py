"""The package's one-way layering (docs/architecture.md): every module imports only its own layer
or lower ones, and the module import graph has no cycle. Imports are read with ``ast`` from the
source, function-local ones included (a local import hides a cycle from Python, not from us)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "knee_drake"

#: Layer of each package under knee_drake/ (modules directly in knee_drake/ are the base, 0).
LAYERS = {"config": 1, "data": 2, "laws": 2, "model": 3, "systems": 4, "build": 5,
          "experiments": 6, "gait": 6, "app": 7}
#: Base modules (layer 0); ``__main__`` is the command itself and sits on top.
TOP_MODULES = {"knee_drake.__main__": 8}

#: Known upward imports, each with the reason and the step that removes it. Empty is the goal;
#: a new entry needs a reason, not a convenience.
ALLOWED_UPWARD: dict[tuple[str, str], str] = {}

#: Longest module allowed under knee_drake/ (lines): a longer one is split by what it does.
MAX_MODULE_LINES = 900


def module_name(path: Path, root: Path = PACKAGE) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> int:
    if module in TOP_MODULES:
        return TOP_MODULES[module]
    parts = module.split(".")
    if len(parts) <= 2 and (len(parts) == 1 or parts[1] not in LAYERS):
        return 0
    if parts[1] not in LAYERS:
        raise AssertionError(f"{module}: package knee_drake.{parts[1]} has no layer in tests/test_layers.py LAYERS")
    return LAYERS[parts[1]]


def resolve(name: str, known: set[str]) -> str | None:
    """The knee_drake module an import name refers to (a module, or the module holding the name)."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(path: Path, module: str, known: set[str]) -> list[tuple[str, int]]:
    """(imported knee_drake module, line) for every import statement in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            # ``from pkg import sub`` imports the submodule sub; ``from mod import name`` the module.
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for n in names:
            if n == "knee_drake" or n.startswith("knee_drake."):
                target = resolve(n, known)
                if target and target != module:
                    out.append((target, node.lineno))
    return out


def import_graph(root: Path = PACKAGE) -> dict[str, list[tuple[str, int]]]:
    files = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    known = set(files)
    return {m: imports_of(p, m, known) for m, p in files.items()}


def layer_violations(graph) -> list[str]:
    bad = []
    for m, edges in graph.items():
        for target, line in edges:
            if layer_of(target) > layer_of(m) and (m, target) not in ALLOWED_UPWARD:
                bad.append(f"{m} (layer {layer_of(m)}, line {line}) imports {target} (layer {layer_of(target)})")
    return sorted(set(bad))


def find_cycle(graph) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None. The package itself (``knee_drake``) is left
    out as a target: importing ``knee_drake.x`` runs knee_drake/__init__.py, which imports nothing."""
    edges = {m: sorted({t for t, _ in e}) for m, e in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in edges.get(m, []):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                c = visit(t)
                if c:
                    return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(edges):
        if m not in state:
            c = visit(m)
            if c:
                return c
    return None


def test_every_package_has_a_layer():
    for m in import_graph():
        layer_of(m)


def test_no_module_imports_a_higher_layer():
    bad = layer_violations(import_graph())
    assert not bad, "upward imports (see docs/architecture.md, layers):\n" + "\n".join(bad)


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_allowed_upward_imports_still_exist():
    """An exception that is no longer needed is removed, not kept as a licence."""
    graph = import_graph()
    for m, target in ALLOWED_UPWARD:
        assert target in {t for t, _ in graph.get(m, [])}, f"ALLOWED_UPWARD entry {m} -> {target} is stale: remove it"


def long_modules(root: Path = PACKAGE, limit: int = MAX_MODULE_LINES) -> list[str]:
    """``"<module path>: <n> lines"`` for every module under ``root`` longer than ``limit``."""
    out = []
    for p in sorted(root.rglob("*.py")):
        n = len(p.read_text(encoding="utf-8").splitlines())
        if n > limit:
            out.append(f"{p.relative_to(root.parent)}: {n} lines")
    return out


def test_no_module_over_the_size_limit():
    long = long_modules()
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them by what they do):\n" + "\n".join(long)


def test_size_check_names_a_long_module(tmp_path):
    root = tmp_path / "knee_drake"
    _write(root, "__init__.py", "")
    _write(root, "app/big.py", "x = 1\n" * 12)
    _write(root, "app/small.py", "x = 1\n" * 10)
    assert long_modules(root, limit=10) == [str(Path("knee_drake/app/big.py")) + ": 12 lines"]


def _write(root: Path, rel: str, text: str):
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


def test_checker_catches_an_upward_and_a_local_import_and_a_cycle(tmp_path):
    root = tmp_path / "knee_drake"
    _write(root, "__init__.py", "")
    _write(root, "errors.py", "")
    for pkg in ("model", "build", "app"):
        _write(root, f"{pkg}/__init__.py", "")
    _write(root, "model/a.py", "def f():\n    from knee_drake.build import k\n")  # local, upward
    _write(root, "build/k.py", "from knee_drake.model import a\nfrom knee_drake.errors import X\n")
    _write(root, "app/x.py", "from . import y\n")
    _write(root, "app/y.py", "import knee_drake.app.x\n")
    graph = import_graph(root)
    bad = layer_violations(graph)
    assert bad == ["knee_drake.model.a (layer 3, line 2) imports knee_drake.build.k (layer 5)"]
    cycle = find_cycle(graph)
    assert cycle is not None and cycle[0] == cycle[-1] and len(cycle) == 3
    assert set(cycle) in ({"knee_drake.model.a", "knee_drake.build.k"}, {"knee_drake.app.x", "knee_drake.app.y"})


if __name__ == "__main__":
    pytest.main([__file__, "-q"])
