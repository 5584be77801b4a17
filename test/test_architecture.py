"""Architecture rules that the code must keep: ROS-free numerics, ruff-clean sources."""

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
