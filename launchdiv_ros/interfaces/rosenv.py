"""Run-time environment for ROS 2 from PyPI wheels, so nothing has to be sourced.

The Jazzy wheels install into the venv prefix with the usual ROS layout. ``ament_index_python``
finds packages (and the message definitions the recorder embeds) through ``AMENT_PREFIX_PATH``,
and rclpy loads the middleware named by ``RMW_IMPLEMENTATION``. Both are set here, before rclpy is
imported, unless the user has set them already. Child processes inherit them.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

DEFAULT_RMW = "rmw_fastrtps_cpp"


def prepare() -> None:
    """Set AMENT_PREFIX_PATH and RMW_IMPLEMENTATION for this process and its children."""
    prefix = sys.prefix
    current = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in current:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join([*current, prefix])
    os.environ.setdefault("RMW_IMPLEMENTATION", DEFAULT_RMW)


def process_start_time() -> float:
    """When this process started (epoch s, to the kernel's 10 ms tick), from /proc; NaN where
    there is no /proc."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime "))
    except (OSError, ValueError, IndexError, StopIteration):
        return math.nan
    return boot + ticks / os.sysconf("SC_CLK_TCK")
