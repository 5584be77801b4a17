"""3D markers: the Cp colour scale, the surface triangles and the deformed axis, and back.

Checked against independent computations: the triangle areas sum to the mesh's own panel areas,
the colours invert to Cp within float32 rounding after a CDR round trip, the deformed axis gives
back the deflections it was built from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from launchdiv_ros.interfaces import markers as viz
from launchdiv_ros.interfaces import rosenv

rosenv.prepare()

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402


def test_colour_scale_ends_middle_and_inverse() -> None:
    rgba = viz.cp_colors([-1.0, 0.5, 2.0], -1.0, 2.0)
    np.testing.assert_array_equal(rgba[0], [0, 0, 1, 1])  # blue at cp_min
    np.testing.assert_array_equal(rgba[1], [1, 1, 1, 1])  # white at mid-range
    np.testing.assert_array_equal(rgba[2], [1, 0, 0, 1])  # red at cp_max
    cp = np.linspace(-1.3, 0.9, 1001)
    back = viz.cp_from_colors(viz.cp_colors(cp, -1.3, 0.9).astype(np.float32), -1.3, 0.9)
    np.testing.assert_allclose(back, cp, atol=2.2 * 2**-24 * 2.2)  # float32 colour rounding
    # outside the range: clipped to the end colours
    np.testing.assert_array_equal(viz.cp_colors([5.0], -1, 1)[0], [1, 0, 0, 1])
    # a constant field is mid-scale (no division by zero)
    np.testing.assert_array_equal(viz.cp_colors([0.3, 0.3], 0.3, 0.3), np.ones((2, 4)))


def _sample_mesh():
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.core.aero.mesh import Resolution, mesh_vehicle
    from launchdiv_ros.core.io import load_vehicle

    vehicle = load_vehicle(str(SAMPLE_VEHICLE))
    return mesh_vehicle(vehicle.geometry, Resolution.preset("coarse"))


def test_surface_markers_cover_the_mesh_and_round_trip_through_cdr() -> None:
    mesh = _sample_mesh()
    cp = np.cos(3.0 * mesh.centroids[:, 0]) - mesh.centroids[:, 2]
    message = viz.surface_markers(mesh.vertices, mesh.panels, cp, component=mesh.component,
                                  mach=0.3, alpha_deg=5.0, reference_length=0.16,
                                  reference_area=0.0201)
    surfaces = [m for m in message.markers if m.ns == viz.SURFACE_NS]
    assert {m.type for m in surfaces} == {Marker.TRIANGLE_LIST}
    assert sorted(m.id for m in surfaces) == sorted(np.unique(mesh.component).tolist())
    assert all(m.header.frame_id == viz.FRAME for m in message.markers)
    # two triangles per quad: their areas sum to the mesh's panel areas (triangles: one is empty)
    points = np.concatenate([[[p.x, p.y, p.z] for p in m.points] for m in surfaces])
    tri = points.reshape(-1, 3, 3)
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert areas.sum() == pytest.approx(float(np.sum(mesh.areas)), rel=1e-3)

    wire = deserialize_message(serialize_message(message), MarkerArray)
    read = viz.surface_from_markers(wire)
    order = viz.surface_order(mesh.component)
    np.testing.assert_allclose(read.cp, cp[order], atol=1e-6 * np.ptp(cp), rtol=0)
    np.testing.assert_array_equal(read.component, mesh.component[order])
    np.testing.assert_allclose(read.vertices[read.panels], mesh.corners[order], atol=1e-12)
    assert read.legend == {"cp_min": float(cp.min()), "cp_max": float(cp.max()), "mach": 0.3,
                           "alpha_deg": 5.0, "d_ref_m": 0.16, "a_ref_m2": 0.0201}


def test_surface_markers_refuse_bad_input() -> None:
    with pytest.raises(ValueError, match="cp"):
        viz.surface_markers(np.zeros((4, 3)), [[0, 1, 2, 3]], [0.1, 0.2])
    with pytest.raises(ValueError, match="finite"):
        viz.surface_markers(np.zeros((4, 3)), [[0, 1, 2, 3]], [math.nan])
    with pytest.raises(ValueError, match="surface"):
        viz.surface_from_markers(MarkerArray())


def test_deformation_marker_is_the_exaggerated_axis_at_the_step_time() -> None:
    x = np.linspace(0.2, 3.5, 10)
    y = 1e-3 * np.sin(x)
    message = viz.deformation_markers(x, y, time_s=0.013, run_id="run_07", exaggeration=40.0)
    axis = next(m for m in message.markers if m.type == Marker.LINE_STRIP)
    assert axis.ns == "run_07" + viz.AXIS_NS_SUFFIX
    assert (axis.header.stamp.sec, axis.header.stamp.nanosec) == (0, 13_000_000)
    z = np.array([p.z for p in axis.points])
    np.testing.assert_allclose(z, 40.0 * y, rtol=1e-15)
    wire = deserialize_message(serialize_message(message), MarkerArray)
    got_x, got_y, k = viz.deflection_from_markers(wire)
    assert k == 40.0
    np.testing.assert_array_equal(got_x, x)
    np.testing.assert_allclose(got_y, y, rtol=1e-15)
    with pytest.raises(ValueError, match="exaggeration"):
        viz.deformation_markers(x, y, time_s=0.0, run_id="r", exaggeration=0.0)
    with pytest.raises(ValueError, match="one length"):
        viz.deformation_markers(x, y[:-1], time_s=0.0, run_id="r")


@pytest.mark.ros
def test_viz_node_publishes_surface_and_deformed_axis(monkeypatch: pytest.MonkeyPatch) -> None:
    """The node on an isolated DDS domain: latched surface, one axis marker per state sample."""
    import os
    import time

    monkeypatch.setenv("ROS_DOMAIN_ID", str(200 + (os.getpid() + 7) % 31))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from launchdiv_ros.interfaces import messages, topics
    from launchdiv_ros.nodes import viz_node

    mesh = _sample_mesh()
    cp = mesh.centroids[:, 0] - 1.0
    # the panel solution is tested elsewhere (and slow): the node's plumbing is tested here
    monkeypatch.setattr(viz_node, "surface_message", lambda vehicle, res, mach, alpha:
                        viz.surface_markers(mesh.vertices, mesh.panels, cp,
                                            component=mesh.component, mach=mach,
                                            alpha_deg=alpha))
    from dds import fresh_domain

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=fresh_domain())
    try:
        node = viz_node.VizNode(context=context)
        probe = rclpy.create_node("viz_probe", context=context)
        got: dict[str, list] = {"surface": [], "axis": []}
        probe.create_subscription(MarkerArray, topics.VIZ_SURFACE, got["surface"].append,
                                  topics.qos_profile(topics.VIZ_SURFACE))
        probe.create_subscription(MarkerArray, topics.VIZ_DEFORMATION, got["axis"].append,
                                  topics.qos_profile(topics.VIZ_DEFORMATION))
        modes_pub = probe.create_publisher(Float64MultiArray, topics.MODES,
                                           topics.qos_profile(topics.MODES))
        from sensor_msgs.msg import JointState

        state_pub = probe.create_publisher(JointState, topics.STATE,
                                           topics.qos_profile(topics.STATE))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(probe)
        x = np.linspace(0.184, 3.496, 10)
        basis = type("B", (), {"stations_x": x, "deflection": np.ones((2, 10)),
                               "slope": np.zeros((2, 10))})()
        modes_pub.publish(messages.modes_to_message(basis))
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and (node.stations_x is None or not got["surface"]):
            executor.spin_once(timeout_sec=0.05)
        assert node.stations_x is not None and got["surface"], "no modes or surface"
        names = topics.station_names(10)
        y = 1e-3 * np.arange(10)
        for k in range(3):
            state_pub.publish(messages.state_to_message("run_x", 0.001 * k, (k + 1) * y,
                                                        np.zeros(10), np.zeros(10), names))
        while time.monotonic() < deadline and len(got["axis"]) < 3:
            executor.spin_once(timeout_sec=0.05)
        read = viz.surface_from_markers(got["surface"][-1])
        np.testing.assert_allclose(read.cp, cp[viz.surface_order(mesh.component)],
                                   atol=1e-6 * np.ptp(cp))
        assert len(got["axis"]) == 3
        for k, message in enumerate(got["axis"]):
            gx, gy, _ = viz.deflection_from_markers(message)
            np.testing.assert_array_equal(gx, x)
            np.testing.assert_allclose(gy, (k + 1) * y, rtol=1e-12, atol=1e-18)
        executor.shutdown()
        node.close()
    finally:
        context.try_shutdown()
