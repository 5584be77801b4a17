"""The vehicle's frame for 3D tools: one static transform ``world`` → ``vehicle``.

The markers (:mod:`launchdiv_ros.interfaces.markers`) are drawn in frame ``vehicle``: x along the
axis from the nose tip aft, z up. A 3D view (Foxglove's 3D panel, RViz) places a frame only
through a transform tree; the body frame is fixed here (no trajectory is flown), so the tree is
one identity transform from ``world`` to ``vehicle`` on ``/tf_static`` (tf2_msgs/TFMessage,
latched), which is where both tools look for static transforms.

tf2_msgs has no Python wheel for this ROS distribution, so the message is serialized here (CDR,
little endian: a sequence of one geometry_msgs/TransformStamped) with its ros2msg definition
written out from the installed geometry_msgs files. The recorder writes it at the head of every
bag and the live Foxglove bridge serves it; a live RViz (which reads DDS, not the bridge) needs a
``static_transform_publisher`` from world to vehicle, or its fixed frame set to ``vehicle``.
"""

from __future__ import annotations

import struct

from launchdiv_ros.interfaces.markers import FRAME as VEHICLE_FRAME
from launchdiv_ros.interfaces.msgdefs import SEPARATOR, message_definition

TF_STATIC = "/tf_static"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
WORLD_FRAME = "world"

__all__ = ["TF_MESSAGE", "TF_STATIC", "VEHICLE_FRAME", "WORLD_FRAME", "static_transform_cdr",
           "tf_message_definition"]


def tf_message_definition() -> str:
    """The concatenated ros2msg definition of tf2_msgs/msg/TFMessage (rosbag2's layout)."""
    return ("geometry_msgs/TransformStamped[] transforms\n"
            f"{SEPARATOR}\nMSG: geometry_msgs/TransformStamped\n"
            + message_definition("geometry_msgs/msg/TransformStamped"))


def static_transform_cdr(stamp_ns: int = 0, parent: str = WORLD_FRAME,
                         child: str = VEHICLE_FRAME) -> bytes:
    """The serialized TFMessage holding the identity transform ``parent`` → ``child`` stamped
    ``stamp_ns`` (ns since the epoch; 0 by default: a static transform holds at every time, and
    the same bytes then come from the recorder and the bridge), padded to whole 4-byte units as
    DDS carries it."""
    out = bytearray(b"\x00\x01\x00\x00")  # CDR, little endian

    def align(size: int) -> None:
        out.extend(b"\0" * (-(len(out) - 4) % size))  # alignment counts from after the header

    def uint32(value: int) -> None:
        align(4)
        out.extend(struct.pack("<I", value))

    def string(text: str) -> None:
        data = text.encode("utf-8") + b"\0"
        uint32(len(data))
        out.extend(data)

    uint32(1)  # one transform
    align(4)
    out.extend(struct.pack("<iI", stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000))
    string(parent)
    string(child)
    align(8)
    out.extend(struct.pack("<7d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))  # translation, quaternion
    out.extend(b"\0" * (-len(out) % 4))
    return bytes(out)
