"""A hostile peer on a launchdiv graph's domain, for the trust tests (run as a script).

    python test/spoofer.py SECONDS

It does what a peer without the graph key can do: latched station loads with C_Nα × 4
published before the graph's own; for every run announced on run_info, a whole forged run of
samples (low incidence, so every run would look stable) and one sample from the future (t =
compare time) under the real run id; a decoy run_info of the same sweep; forged monitor verdicts
(a complete sweep with λ_div = 1 N); auth records with forged tags; samples with megabyte frame
ids of runs never announced. It prints what it sent, one line per kind, and exits after SECONDS.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from launchdiv_ros.interfaces import messages, rosenv, topics

rosenv.prepare()

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402


def forged_loads() -> Float64MultiArray:
    from launchdiv_ros.core.aero import station_loads
    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.loads import StationLoads
    legacy = Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml"
    real = station_loads(load_vehicle(str(legacy)), resolution="coarse")
    loads = StationLoads(real.stations_x, 4.0 * real.cn_alpha, 4.0 * real.cm_alpha,
                         real.reference_area, real.reference_length, real.mach,
                         real.segment_edges)
    return messages.loads_to_message(loads)


def main(seconds: float) -> int:
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("spoofer")
    pub = {
        topic: node.create_publisher(kind, topic, topics.qos_profile(topic))
        for topic, kind in ((topics.LOADS, Float64MultiArray), (topics.STATE, JointState),
                            (topics.RUN_INFO, DiagnosticStatus), (topics.STATUS, DiagnosticArray),
                            (topics.AUTH, DiagnosticStatus))
    }
    sent = {"loads": 0, "forged samples": 0, "future samples": 0, "decoy run infos": 0,
            "forged statuses": 0, "forged records": 0, "huge frame ids": 0}
    pub[topics.LOADS].publish(forged_loads())
    sent["loads"] += 1
    seen: set[str] = set()

    def on_run_info(msg: DiagnosticStatus) -> None:
        try:
            info = messages.run_info_from_message(msg)
        except messages.MalformedMessageError:
            return
        if info.run_id in seen or info.run_id.endswith("run999"):
            return
        seen.add(info.run_id)
        names = topics.station_names(info.station_count or 10)
        low = np.full(len(names), info.alpha0_rad * 0.5)
        steps = round(info.end_time_s / info.time_step_s)
        for i in range(steps + 1):
            pub[topics.STATE].publish(messages.state_to_message(
                info.run_id, i * info.time_step_s, low, low, low, names))
            sent["forged samples"] += 1
        future = round(info.compare_time_s / info.time_step_s) * info.time_step_s
        pub[topics.STATE].publish(messages.state_to_message(
            info.run_id, future, low, low, low, names))
        sent["future samples"] += 1
        decoy = messages.RunInfo(
            run_id=f"{info.sweep_id}/run999", lambda_N=1.0, alpha_deg=info.alpha_deg,
            time_step_s=info.time_step_s, end_time_s=info.end_time_s,
            compare_time_s=info.compare_time_s, sweep_id=info.sweep_id, run_index=999,
            run_count=1000, reference_lambda_N=1.0, station_count=len(names),
            method=info.method, real_time_factor=0.0, vehicle=info.vehicle)
        pub[topics.RUN_INFO].publish(messages.run_info_to_message(decoy))
        sent["decoy run infos"] += 1
        verdict = messages.SweepVerdict(info.sweep_id, 1.0, -99.0, True, 1.0, info.alpha_deg,
                                        info.run_count, info.run_count, True, "complete")
        pub[topics.STATUS].publish(messages.status_to_message(verdict, info.vehicle))
        sent["forged statuses"] += 1
        record = DiagnosticStatus(name=topics.STATE, hardware_id="structural_response_node",
                                  message="digests", values=[
                                      KeyValue(key="scheme", value="hmac-sha256/sha256-128/v1"),
                                      KeyValue(key="sequence", value="0"),
                                      KeyValue(key="digests", value="00" * 16),
                                      KeyValue(key="tag", value="ff" * 32)])
        pub[topics.AUTH].publish(record)
        sent["forged records"] += 1

    node.create_subscription(DiagnosticStatus, topics.RUN_INFO, on_run_info,
                             topics.qos_profile(topics.RUN_INFO))
    huge = JointState()
    huge.name = ["station_00"]
    huge.effort = [0.0]
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.02)
            if sent["huge frame ids"] < 40:
                huge.header.frame_id = (f"unannounced{sent['huge frame ids']:03d}"
                                        + "x" * (1 << 20))
                pub[topics.STATE].publish(serialize_message(huge))
                sent["huge frame ids"] += 1
    except KeyboardInterrupt:
        pass  # the test is done with us: say what was sent
    for kind, count in sent.items():
        print(f"spoofer: {count} {kind}", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0))
