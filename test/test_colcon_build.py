"""The package builds as a ROS workspace with colcon, and its installed entry point runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _source_files() -> list[str]:
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split()
    return [f for f in listed if (ROOT / f).is_file()]


@pytest.mark.slow
def test_colcon_build_installs_a_runnable_package(tmp_path: Path) -> None:
    colcon = shutil.which("colcon", path=str(BIN))
    assert colcon is not None, "colcon-core is a test dependency (setup.py extras 'test')"
    package = tmp_path / "ws" / "src" / "launchdiv_ros"
    for name in _source_files():
        target = package / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    ws = tmp_path / "ws"
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    build = subprocess.run([colcon, "build", "--event-handlers", "console_direct-"], cwd=ws,
                           env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]

    install = ws / "install" / "launchdiv_ros"
    marker = install / "share" / "ament_index" / "resource_index" / "packages" / "launchdiv_ros"
    assert marker.is_file()
    assert (install / "share" / "launchdiv_ros" / "package.xml").is_file()
    sample = install / "share" / "launchdiv_ros" / "config" / "sample_vehicle.yaml"
    assert sample.is_file()
    executable = install / "lib" / "launchdiv_ros" / "launchdiv"
    assert executable.is_file(), "setup.cfg must put scripts under lib/launchdiv_ros"
    for node in ("panel_loads_node", "modal_basis_node", "structural_response_node",
                 "divergence_monitor_node", "recorder_node"):
        assert (install / "lib" / "launchdiv_ros" / node).is_file(), node

    site = install / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    run_env = dict(env, PYTHONPATH=str(site / "site-packages"))
    probe = "import launchdiv_ros; print(launchdiv_ros.__file__)"
    where = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=run_env,
                           capture_output=True, text=True, check=True)
    assert where.stdout.strip().startswith(str(install)), where.stdout
    result = subprocess.run([sys.executable, str(executable), "validate", str(sample), "--json"],
                            cwd=tmp_path, env=run_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["station_count"] == 14  # the sample's fourteen lumps
    for name in ("sample_trajectory.csv", "sample_motor.eng"):  # its flight and its motor
        assert (install / "share" / "launchdiv_ros" / "config" / name).is_file(), name
