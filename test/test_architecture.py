"""Architecture rules that the code must keep (docs/architecture.md states them): ROS-free
numerics, the packages' dependency order, no import cycle, one registry of nodes, ruff-clean
sources, nothing pointing outside the repository."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "launchdiv_ros" / "core"
FORBIDDEN_IN_CORE = ("rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs", "std_srvs",
                     "rosidl_runtime_py", "launchdiv_ros.nodes", "launchdiv_ros.cli")


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.append(node.module)
    return names


def test_core_never_imports_ros() -> None:
    offenders = []
    files = sorted(CORE.rglob("*.py"))
    assert len(files) >= 5
    for path in files:
        for name in _imports(path):
            if any(name == f or name.startswith(f + ".") for f in FORBIDDEN_IN_CORE):
                offenders.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not offenders, offenders


def test_core_imports_without_rclpy_available() -> None:
    # A fresh interpreter with rclpy made unimportable must still import every core module.
    modules = [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in CORE.rglob("*.py")]
    code = ("import sys; sys.modules['rclpy'] = None\n"
            + "".join(f"import {m.removesuffix('.__init__')}\n" for m in modules))
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is a test dependency (setup.py extras 'test') and must be installed")
    result = subprocess.run([ruff, "check", "--no-cache", "."], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_package_xml_declares_every_ros_package_the_code_imports() -> None:
    import xml.etree.ElementTree as ET

    declared = {e.text for e in ET.parse(ROOT / "package.xml").getroot().iter("exec_depend")}
    share = Path(sys.prefix) / "share"
    sources = [*sorted((ROOT / "launchdiv_ros").rglob("*.py")),
               *sorted((ROOT / "launch").glob("*.py"))]
    imported = {name.split(".")[0] for path in sources for name in _imports(path)}
    ros = {name for name in imported if (share / name / "package.xml").is_file()}
    ros |= {name for name in imported if name in ("launch", "launch_ros")}
    assert {"rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs"} <= ros
    assert ros - declared == set(), f"add <exec_depend> for {sorted(ros - declared)}"


# --- the dependency rules of docs/architecture.md -------------------------------------------

PACKAGE = ROOT / "launchdiv_ros"
# Each package and what it may import from launchdiv_ros (itself included); every import
# statement counts, at module level or inside a function.
MAY_IMPORT: dict[str, set[str]] = {
    "core": {"core"},
    "interfaces": {"core", "interfaces"},
    "bag": {"core", "interfaces", "bag"},
    "plots": {"core", "plots"},
    "report": {"core", "interfaces", "bag", "plots", "report"},
    "nodes": {"core", "interfaces", "bag", "nodes"},
    "runtime": {"core", "interfaces", "bag", "runtime", "nodes.registry"},
    "study": {"core", "study"},
    "cli": {"core", "interfaces", "bag", "plots", "report", "runtime", "study", "cli"},
    "api": {"core", "interfaces", "bag", "report", "api"},
    "testing": {"core", "interfaces", "runtime", "testing"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the launchdiv_ros modules it imports (``from pkg import sub`` counts as the
    submodule when ``sub`` is one)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}

    def resolve(name: str) -> str | None:
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            if ".".join(parts[:i]) in modules:
                return ".".join(parts[:i])
        return None

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                found |= {resolve(a.name) for a in node.names
                          if a.name.startswith("launchdiv_ros")} - {None}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and \
                    node.module.startswith("launchdiv_ros"):
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    found.add(sub if sub in modules else resolve(node.module))
        found.discard(name)
        found.discard(None)
        graph[name] = found
    return graph


def _package(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def test_packages_import_only_what_the_architecture_allows() -> None:
    graph = _import_graph()
    assert len(graph) > 50
    offenders = []
    for module, imported in sorted(graph.items()):
        allowed = MAY_IMPORT.get(_package(module))
        if allowed is None:
            continue  # launchdiv_ros/__init__.py
        for target in sorted(imported):
            package = _package(target)
            subpackage = ".".join(target.split(".")[1:3])
            if target != "launchdiv_ros" and package not in allowed and \
                    subpackage not in allowed:
                offenders.append(f"{module} imports {target}")
    assert not offenders, offenders


def test_no_import_cycle_anywhere() -> None:
    graph = _import_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(node: str) -> None:  # Tarjan's strongly connected components
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for nxt in graph.get(node, ()):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    assert not cycles, cycles


def test_no_node_module_is_imported_by_the_report_or_the_cli() -> None:
    graph = _import_graph()
    offenders = [f"{m} imports {t}" for m, imported in graph.items()
                 if _package(m) in ("report", "cli") for t in imported if _package(t) == "nodes"]
    assert not offenders, offenders


def test_one_registry_of_nodes_behind_setup_the_graph_and_the_launch_file() -> None:
    from launchdiv_ros.nodes.registry import NODES

    modules = {spec.module for spec in NODES}
    assert {p.stem for p in (PACKAGE / "nodes").glob("*_node.py")} == modules
    setup = (ROOT / "setup.py").read_text()
    assert "registry.py" in setup and "NODES = [" not in setup, "setup.py must read the registry"
    launch = (ROOT / "launch" / "launchdiv.launch.py").read_text()
    assert "registry" in launch


def test_nothing_points_outside_the_repository() -> None:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.split()
    outside = ("../shared", "shared/reference", "physics.md")
    offenders = []
    for name in listed:
        # this file names the words it looks for
        if name == "test/test_architecture.py" or not name.endswith(
                (".py", ".md", ".yaml", ".json", ".toml", ".cfg", ".txt")):
            continue
        text = (ROOT / name).read_text(errors="replace")
        offenders += [f"{name}: {word}" for word in outside if word in text]
    assert not offenders, offenders
