"""The package's layering, read from the source with ``ast`` (nothing is imported).

Every ``import`` counts, also one inside a function (a lazy import is still a dependency);
only the lines under ``if __name__ == "__main__":`` do not (they run when the module is the
program, never on import). Rules (docs/testing.md, "Layers"):

- ``errors`` and ``constants`` are the bottom: they import nothing of the package;
- ``params`` imports only ``errors`` and ``safe_yaml`` (no plant, physics, solvers, cli, ...);
- ``physics`` imports only ``params``, ``errors`` and ``safe_yaml``, and nothing of ROS;
- ``studies`` and ``measurement`` import nothing from ``cli``;
- no circle among the top-level parts (sub-packages and top-level modules), nor among the
  modules of ``ros.lockstep``;
- ``testing`` (helpers of the tests) is imported by no other part;
- no ``importlib.import_module("dct_mount_sim...")`` with a literal name and no own import
  inside ``try: ... except ImportError``: the package's own parts are imported with plain
  imports, so this graph is the real one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = "dct_mount_sim"
ROOT = Path(__file__).resolve().parents[2] / PKG
ROS_MODULES = ("rclpy", "rosidl_runtime_py", "rosbag2_py", "builtin_interfaces", "launch_ros")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_main_guard(node: ast.AST) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__")


def _walk(node: ast.AST):
    """``ast.walk`` without the bodies of ``if __name__ == "__main__":``."""
    for child in ast.iter_child_nodes(node):
        if _is_main_guard(child):
            continue
        yield child
        yield from _walk(child)


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(n, ast.Name) and n.id in ("ImportError", "ModuleNotFoundError") for n in names)


def _scan():
    """``({module: {imported module, ...}}, [(module, hidden import)], known modules)``."""
    files = sorted(ROOT.rglob("*.py"))
    known = {_module_name(p) for p in files}
    imports: dict[str, set[str]] = {}
    hidden = []
    for path in files:
        mod = _module_name(path)
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        out = imports.setdefault(mod, set())
        for node in _walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for a in node.names:   # ``from pkg import submodule`` depends on the submodule
                    sub = f"{target}.{a.name}"
                    out.add(sub if sub in known else target)
            elif isinstance(node, ast.Try) and any(_catches_import_error(h) for h in node.handlers):
                for inner in node.body:
                    for n in ast.walk(inner):
                        if (isinstance(n, ast.ImportFrom) and (n.level or (n.module or "").startswith(PKG))) or (
                                isinstance(n, ast.Import) and any(a.name.startswith(PKG) for a in n.names)):
                            hidden.append((mod, f"try: import ... except ImportError (line {n.lineno})"))
            if (isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name))
                  and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
                  and node.args and isinstance(node.args[0], ast.Constant)
                  and str(node.args[0].value).startswith(PKG)):
                hidden.append((mod, f"import_module({node.args[0].value!r})"))
    return imports, hidden, known


def _part(module: str) -> str | None:
    """Top-level part of a module of the package (``dct_mount_sim.ros.nodes.x`` -> ``ros``)."""
    parts = module.split(".")
    if parts[0] != PKG or len(parts) < 2:
        return None
    return parts[1]


@pytest.fixture(scope="module")
def graph():
    imports, hidden, known = _scan()
    edges: dict[tuple[str, str], list[str]] = {}
    for mod, targets in imports.items():
        src = _part(mod)
        for t in targets:
            dst = _part(t)
            if src and dst and src != dst:
                edges.setdefault((src, dst), []).append(f"{mod} -> {t}")
    return imports, edges, hidden


def test_scanner_sees_the_package(graph):
    imports, edges, _ = graph
    assert len(imports) > 100
    # edges every version of the package has: if these vanish, the scanner is broken
    assert ("physics", "params") in edges and ("cli", "solvers") in edges and ("ros", "cosim") in edges


def _offending(imports, part: str, allowed: set[str]) -> list[str]:
    bad = []
    for mod, targets in sorted(imports.items()):
        if _part(mod) != part:
            continue
        for t in sorted(targets):
            dst = _part(t)
            if dst is not None and dst != part and dst not in allowed:
                bad.append(f"{mod} -> {t}")
    return bad


@pytest.mark.parametrize("bottom", ["errors", "constants"])
def test_bottom_imports_nothing_of_the_package(graph, bottom):
    imports, _, _ = graph
    assert f"dct_mount_sim.{bottom}" in imports, f"dct_mount_sim/{bottom}.py: missing"
    bad = _offending(imports, bottom, set())
    assert bad == [], f"{bottom} imports the package: " + "; ".join(bad)


def test_testing_helpers_are_imported_by_no_other_part(graph):
    imports, _, _ = graph
    bad = sorted(f"{m} -> {t}" for m, ts in imports.items() if _part(m) not in ("testing", None)
                 for t in ts if _part(t) == "testing")
    assert bad == [], "the package imports its test helpers: " + "; ".join(bad)


def test_params_imports_no_model_solver_or_front_end(graph):
    imports, _, _ = graph
    bad = _offending(imports, "params", {"errors", "safe_yaml"})
    assert bad == [], "params imports above itself: " + "; ".join(bad)


def test_physics_imports_only_params_and_no_ros(graph):
    imports, _, _ = graph
    bad = _offending(imports, "physics", {"params", "errors", "safe_yaml"})
    assert bad == [], "physics imports above itself: " + "; ".join(bad)
    ros = sorted(f"{m} -> {t}" for m, ts in imports.items() if _part(m) == "physics" for t in ts
                 if t.split(".")[0] in ROS_MODULES or t.split(".")[0].endswith("_msgs"))
    assert ros == [], "physics imports ROS: " + "; ".join(ros)


@pytest.mark.parametrize("part", ["studies", "measurement"])
def test_command_modules_do_not_import_the_cli(graph, part):
    imports, _, _ = graph
    bad = [line for line in _offending(imports, part, set()) if line.split(" -> ")[1] == "dct_mount_sim.cli"]
    assert bad == [], f"{part} imports the command line: " + "; ".join(bad)


def _cycle(edges) -> list[str] | None:
    """One circle of the part graph as [a, b, ..., a], or None."""
    succ: dict[str, set[str]] = {}
    for a, b in edges:
        succ.setdefault(a, set()).add(b)
    state: dict[str, int] = {}   # 1 on the current path, 2 done
    path: list[str] = []

    def visit(n):
        state[n] = 1
        path.append(n)
        for m in sorted(succ.get(n, ())):
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = 2
        return None

    for n in sorted(succ):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_circle():
    assert _cycle({("a", "b"): [], ("b", "c"): [], ("c", "a"): [], ("c", "d"): []}) == ["a", "b", "c", "a"]
    assert _cycle({("a", "b"): [], ("b", "c"): [], ("a", "c"): []}) is None


def test_no_circle_among_top_level_parts(graph):
    _, edges, _ = graph
    cycle = _cycle(edges)
    if cycle:
        links = [f"{a} -> {b} ({edges[(a, b)][0]})" for a, b in zip(cycle, cycle[1:], strict=False)]
        pytest.fail("import circle: " + "; ".join(links))


def test_no_circle_among_lockstep_modules(graph):
    imports, _, _ = graph
    pkg = "dct_mount_sim.ros.lockstep"
    mods = {m for m in imports if m.startswith(pkg + ".")}
    assert {f"{pkg}.participant", f"{pkg}.clock", f"{pkg}.waitloop"} <= mods, "ros/lockstep/: modules missing"
    edges = {(m, t): [] for m in mods for t in imports[m] if t in mods and t != m}
    cycle = _cycle(edges)
    assert cycle is None, "import circle in ros/lockstep: " + " -> ".join(cycle)


def test_own_parts_imported_plainly(graph):
    _, _, hidden = graph
    assert hidden == [], "own modules imported past the import graph (use a plain import): " + "; ".join(
        f"{m}: {what}" for m, what in hidden)
