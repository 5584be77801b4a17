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
    # Monte Carlo studies (launchdiv_ros/study). Each range was tried at both ends: a study runs
    # bit-identical in this process and on a two-worker LocalCluster, and writes its Parquet
    # table, with dask/distributed 2024.8.0, pyarrow 17.0.0, threadpoolctl 3.1.0 and with
    # 2026.11.0, 26.0.1, 3.8.0 (numpy 2.4 both times).
    # Dask distributed runs the samples on a local cluster or an existing one. 2024.8, the
    # lower end, is a release of the numpy 2 era (mid-2024); the calls used (LocalCluster,
    # Client.scatter/submit/run, as_completed) are older still. Dask versions by year.month
    # and announces removals ahead: the cap is the next year's first release. The extra pins
    # distributed to dask's own version.
    "dask[distributed]>=2024.8,<2027",
    # The sample table in Parquet (launchdiv_ros/study/records.py says why Parquet). 17.0 is
    # a release built for numpy 2 (mid-2024); the Table and parquet read/write calls used are
    # stable since 1.0, and pyarrow makes a major release a quarter: the cap allows the next
    # few.
    "pyarrow>=17,<30",
    # One BLAS thread for every sample, in a worker or in this process: a threaded LU splits
    # its sums by the thread count, and the results must be bit-identical whatever runs them.
    "threadpoolctl>=3.1,<4",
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
    # The tests read the Monte Carlo sample table as a user would, in one line of pandas.
    "pandas>=2.2,<4",
]
VALIDATION = list(TRAJECTORY)
# `launchdiv export --format parquet` (pyarrow) and the notebook API's DataFrames (pandas). An
# extra for pandas, not RUNTIME: neither the graph's nodes nor the numerics need it; pyarrow is
# also in RUNTIME (the Monte Carlo table), named here with the same range so the extra says
# what export needs. The Makefile installs it for the tests.
EXPORT = ["pandas>=2.2,<4", "pyarrow>=17,<30"]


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
