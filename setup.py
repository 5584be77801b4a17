"""ament_python package launchdiv_ros.

Every Python dependency is declared here once, pinned to a compatible range; the Makefile
and colcon both install from this file.
"""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "launchdiv_ros"

RUNTIME = [
    "ros-jazzy-rclpy>=7.1,<8",
    "ros-jazzy-common-interfaces>=5.3,<6",
    "ros-jazzy-rmw-fastrtps-cpp>=8.4,<9",
    "ros-jazzy-rosgraph-msgs>=2.0,<3",  # /clock (simulated time); rclpy brings it too
    "numpy>=1.26,<3",
    "scipy>=1.11,<2",
    "mcap>=1.2,<2",
    "mcap-ros2-support>=0.5,<1",
    "pyyaml>=6.0,<7",
    "ruamel.yaml>=0.18,<0.20",
    "matplotlib>=3.8,<4",
    "tqdm>=4.66,<5",
    "foxglove-sdk>=0.30,<0.31",
    # The supersonic influence kernels (core/aero/supersonic_kernels.py) are compiled: their
    # per-pair case analysis (edge type, Mach-cone clipping) is branchy scalar code.
    "numba>=0.61,<1",
]
# RocketPy flies `launchdiv trajectory` (and checks the aerodynamics, docs/validation.md). It
# installs in about 3 s here from wheels, so the test extra carries it and its test runs in CI;
# without it that test skips and `launchdiv trajectory` says how to install it.
TRAJECTORY = ["rocketpy>=1.10,<2"]
TEST = [
    *TRAJECTORY,
    "pytest>=8,<10",
    "ruff>=0.6,<1",
    "rosbags>=0.10,<0.12",
    "websockets>=12,<18",
    "colcon-core>=0.17,<0.22",
    "colcon-ros>=0.5,<0.6",
    "colcon-python-setup-py>=0.2.8,<0.3",
]
VALIDATION = list(TRAJECTORY)
# `launchdiv export --format parquet` (pyarrow) and the notebook API's DataFrames (pandas). An
# extra, not RUNTIME: together about 100 MB installed, and neither the graph's nodes nor the
# numerics need them (CSV export needs neither). The Makefile installs them for the tests.
EXPORT = ["pandas>=2.1,<4", "pyarrow>=14,<27"]


def _node_modules() -> list[str]:
    """The node modules of launchdiv_ros/nodes/registry.py (one console script each), read from
    the file itself: setup.py must not import the package it installs."""
    namespace: dict[str, object] = {}
    path = Path(__file__).resolve().parent / PACKAGE / "nodes" / "registry.py"
    exec(compile(path.read_text(encoding="utf-8"), str(path), "exec"), namespace)
    return [spec.module for spec in namespace["NODES"]]  # type: ignore[attr-defined]


NODES = _node_modules()

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.json")
         + glob("config/*.csv") + glob("config/*.eng")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    package_data={PACKAGE: ["data/*.yaml", "data/*.csv", "data/*.eng"]},
    include_package_data=True,
    install_requires=RUNTIME,
    extras_require={"test": TEST, "validation": VALIDATION, "export": EXPORT,
                    "trajectory": TRAJECTORY},
    python_requires=">=3.11,<3.13",
    zip_safe=True,
    maintainer="launchdiv_ros maintainers",
    maintainer_email="maintainers@launchdiv.invalid",
    description="Aeroelastic divergence of slender unguided launch vehicles as a ROS 2 service.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"launchdiv = {PACKAGE}.cli:main"]
        + [f"{node} = {PACKAGE}.nodes.{node}:main" for node in NODES],
        # the launchdiv_graph fixture for users' own tests (launchdiv_ros.testing.plugin)
        "pytest11": [f"launchdiv = {PACKAGE}.testing.plugin"],
    },
)
