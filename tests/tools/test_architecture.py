"""The layers of docs/architecture.md, checked on the source tree: imports (module level and
inside functions, ``importlib`` calls included) point only downward, no module or package
cycle, and the pure core imports with rclpy and the ROS message packages unavailable."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {
    "acm_vehicle_model": ROOT / "src/acm_vehicle_model",
    "acm_corner_modules": ROOT / "src/acm_corner_modules",
    "yaw_controller": ROOT / "src/yaw_controller",
    "driver_scenarios": ROOT / "src/driver_scenarios",
    "acm_vehicle_sim": ROOT / "src/acm_vehicle_sim",
    "bag_tools": ROOT / "bag_tools",
}
# Bottom to top; a module may import from its own layer and the ones below.
LAYERS = ("core", "protocol", "bags", "shell", "tools")
# acm_vehicle_sim is the tools package but for these pure modules (the engine and its users).
SIM_CORE = {"chassis_sim", "engine", "lockstep", "inprocess", "sweep", "linear_sim",
            "commonroad_mb", "calibrate"}
ROS_PACKAGES = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "builtin_interfaces",
                "std_msgs", "sensor_msgs", "geometry_msgs", "nav_msgs", "rosgraph_msgs",
                "lifecycle_msgs", "diagnostic_msgs", "rcl_interfaces"}


def modules() -> dict[str, Path]:
    out = {}
    for pkg, root in PACKAGES.items():
        for path in sorted((root / pkg).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = modules()


def layer(module: str) -> str:
    package, _, rest = module.partition(".")
    leaf = module.rsplit(".", 1)[-1]
    if module.startswith("acm_vehicle_model.protocol"):
        return "protocol"
    if module.startswith("acm_vehicle_model.shell") or leaf.endswith("_node"):
        return "shell"
    if package == "bag_tools":
        return "tools" if leaf == "cli" else "bags"
    if package == "acm_vehicle_sim" and rest and rest.split(".")[0] not in SIM_CORE:
        return "tools"
    return "core"


def imported(module: str, path: Path) -> Iterator[tuple[str, int]]:
    """(imported name, line) of every import in the file, wherever it stands."""
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                name = ".".join([*base, *([node.module] if node.module else [])])
            else:
                name = node.module or ""
            yield name, node.lineno
            for alias in node.names:
                yield f"{name}.{alias.name}", node.lineno
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            yield node.args[0].value, node.lineno


def edges() -> dict[str, dict[str, int]]:
    """module -> {project module it imports: line}."""
    out: dict[str, dict[str, int]] = {}
    for module, path in MODULES.items():
        targets: dict[str, int] = {}
        for name, line in imported(module, path):
            if name in MODULES and name != module:
                targets.setdefault(name, line)
        out[module] = targets
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_scan_sees_every_kind_of_import() -> None:
    source = textwrap.dedent("""
        import a.b
        from . import c
        from ..d import e
        def f():
            from g import h
            importlib.import_module("i.j")
    """)
    path = ROOT / "tests" / "_probe_imports.py"
    path.write_text(source)
    try:
        names = {n for n, _ in imported("p.q.r", path)}
    finally:
        path.unlink()
    assert {"a.b", "p.q.c", "p.d.e", "g.h", "i.j"} <= names


def test_no_module_cycle() -> None:
    graph = {m: set(t) for m, t in edges().items()}
    assert cycles(graph) == []


def test_no_package_cycle() -> None:
    graph: dict[str, set[str]] = {}
    for module, targets in edges().items():
        source = module.split(".")[0]
        graph.setdefault(source, set()).update(t.split(".")[0] for t in targets
                                               if t.split(".")[0] != source)
    assert cycles(graph) == []


def test_imports_point_only_downward() -> None:
    upward = [f"{MODULES[m].relative_to(ROOT)}:{line}: {layer(m)} {m} imports {layer(t)} {t}"
              for m, targets in edges().items() for t, line in targets.items()
              if LAYERS.index(layer(t)) > LAYERS.index(layer(m))]
    assert upward == []


def test_the_core_names_no_ros_package() -> None:
    found = [f"{MODULES[m].relative_to(ROOT)}:{line}: {name}"
             for m in MODULES if layer(m) in ("core", "bags") or m.endswith("contract")
             for name, line in imported(m, MODULES[m]) if name.split(".")[0] in ROS_PACKAGES]
    assert found == []


def test_the_pure_core_imports_without_rclpy() -> None:
    pure = sorted(m for m in MODULES if layer(m) == "core")
    assert {"acm_vehicle_sim.lockstep", "acm_vehicle_model.plant"} <= set(pure)
    blocked = "; ".join(f"sys.modules[{p!r}] = None" for p in sorted(ROS_PACKAGES))
    code = (f"import importlib, sys; {blocked}\n"
            f"for m in {pure!r}: importlib.import_module(m)\n"
            "print(sorted(m for m, mod in sys.modules.items() if mod is not None\n"
            f"             and m.split('.')[0] in {sorted(ROS_PACKAGES)!r}))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"
