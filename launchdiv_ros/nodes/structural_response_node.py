"""structural_response_node: the time-stepped gust response, one JointState a step.

Subscribes to the load slopes (/launchdiv/aero/loads, with their reference quantities and Mach
number on /launchdiv/vehicle/reference) and the modal basis (/launchdiv/structure/frequencies +
/modes), all latched; every name relative, so the node's namespace moves it. A sweep runs one
gust response per λ (increasing λ): at each run start a DiagnosticStatus on
/launchdiv/response/run_info, then every sample t = 0, Δt, … end_time on
/launchdiv/response/state. A sweep starts on ``~/start``
(std_srvs/Trigger) or, with ``autostart``, as soon as the inputs are there and every node named
in ``required_readers`` (by node name, in this node's namespace) has its subscriptions on
run_info, state and the auth topic listed in the graph and matched: readiness by identity, not by
a count another subscriber could fill. The contract's transient-local durability is the second
guarantee: a reader matched a moment late still receives the history. Whatever the parameters, a
sweep is refused while none of the ``observers`` (the monitor, the recorder) is subscribed to the
state stream: its samples would go nowhere and nothing would say so.

``~/start`` answers with the sweep id; the monitor's verdicts come on the latched status topic
under ``launchdiv/divergence/sweep/<sweep id>`` (docs/interfaces.md: a request/reply sweep).

Stamps: each run has a start stamp, the node clock at its start (the system clock, or /clock
under ``use_sim_time``) but never before the previous run's last sample plus one step, so stamps
increase over a run, a sweep and the node's life; a sample's stamp is that start plus its
simulated time since the gust (the run info says the start). With ``publish_clock`` the node
publishes every sample's stamp on /clock, so a graph on ``use_sim_time`` follows the simulation.

Every message is announced in a signed record on the auth topic (interfaces.auth): the state
stream a batch at a time, the record before the samples it lists. While a sweep runs a heartbeat
record goes out every HEARTBEAT_PERIOD_S, so the monitor can tell a response that is alive but
held back by a slow reader from one that stopped.

With ``aero_coupling`` panel (read-only; empty: the vehicle file's analysis.aero_coupling) the
node also subscribes to the panel coupling's matrices (/launchdiv/aero/modal_stiffness, latched)
and refuses to start a sweep, saying so, until it holds those of its modal basis.

Parameters (docs/interfaces.md): config (read-only), lambda_values (N), alpha_deg (deg),
time_step, end_time, compare_time (s), reference_lambda (N), alpha_study_deg (deg) — each
defaulting to the vehicle file's value (NaN or [] in a params file means "from the vehicle
file"; the resolved value is logged) — method, real_time_factor
(0 = as fast as possible, 1 = wall-clock pace), autostart, required_readers, observers,
publish_clock. A change takes
effect at the next sweep; a running sweep keeps the values it started with.

The stepping is core.response.GustStepper (the same object the offline sweep drives); this node
only paces it and converts its samples to messages.
"""

from __future__ import annotations

import functools
import math
import struct
import sys
import threading
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.loads import AERO_COUPLINGS
from launchdiv_ros.core.response import METHODS, GustStepper, modal_operators, step_count
from launchdiv_ros.interfaces import auth, messages, topics
from launchdiv_ros.interfaces.graph_auth import GraphAuth
from launchdiv_ros.nodes._base import (
    BOOL,
    DOUBLE,
    DOUBLE_ARRAY,
    STRING,
    STRING_ARRAY,
    close_publishers,
    contract_publisher,
    declare_flush_readers,
    declare_from_vehicle,
    descriptor,
    graph_key_of,
    run_node,
    steady_timer,
    vehicle_path,
)
from launchdiv_ros.nodes.registry import MONITOR, RECORDER

if TYPE_CHECKING:
    from launchdiv_ros.core.loads import StationLoads
    from launchdiv_ros.core.modal import ModalBasisLike
    from launchdiv_ros.core.response import ModalOperators

NODE_NAME = "structural_response_node"
# With real_time_factor 0 the publisher outruns its readers; every ACK_WINDOW samples it waits
# until every reliable reader has acknowledged, so the keep-last history (STATE_DEPTH) never
# overwrites a sample a reader has not received. Past ACK_TIMEOUT_S it goes on (and says so): a
# reader that slow loses samples it will count as lost, the stream is not held for it.
ACK_WINDOW = topics.STATE_DEPTH // 4
ACK_TIMEOUT_S = 5.0
HEARTBEAT_PERIOD_S = 0.25
# A paced stream announces the samples due within this much wall time in one record.
ANNOUNCE_AHEAD_S = 0.02
ALPHA_VERDICT_TIMEOUT_S = 5.0  # longest wait for the monitor's verdict on an α-study run, s
# A paced stream sleeps only once it is this far ahead of its wall-clock schedule, then publishes
# the samples that are due in a burst: one sleep (and one DDS wake-up of each reader) per ~20
# samples at 10 kHz instead of one per sample, which halves the publisher's and the readers' CPU.
# A sample leaves at most this early, s.
PACE_AHEAD_S = 0.002
# rosgraph_msgs/Clock serialized: CDR little-endian header, then builtin_interfaces/Time.
_CLOCK_HEAD = b"\x00\x01\x00\x00"
_CLOCK_STAMP = struct.Struct("<iI")


@dataclass(frozen=True)
class SweepPlan:
    """The values a sweep runs with, frozen at its start (λ N, α deg, times s)."""

    sweep_id: str
    lambda_values: tuple[float, ...]
    alpha_deg: float
    time_step: float
    end_time: float
    compare_time: float
    reference_lambda: float
    method: str
    real_time_factor: float
    mach: float = math.nan
    flight_speed: float = 0.0  # U∞ of the aerodynamic damping, m/s; 0 without it
    compare_time_rule: str = ""


def check_sweep_values(values: dict[str, Any], stations: int | None = None) -> None:
    """The sweep rules (core.limits.check_sweep) on the node's parameter values."""
    limits.check_sweep(values, stations)


class StructuralResponseNode(Node):
    """Runs λ sweeps of the gust response and streams every sample."""

    PARAMETERS = (
        "lambda_values", "alpha_deg", "time_step", "end_time", "compare_time",
        "reference_lambda", "method", "real_time_factor", "autostart",
    )

    def __init__(self, **kwargs: Any) -> None:
        key = graph_key_of(kwargs)
        super().__init__(NODE_NAME, **kwargs)
        self.auth = GraphAuth(self, key)
        self.flush_readers = declare_flush_readers(self)
        config = self.declare_parameter(
            "config", "", descriptor("vehicle YAML file (empty: the sample vehicle); gives d_ref, "
                                     "A_ref and the defaults", kind=STRING, read_only=True)
        ).value
        self.vehicle = load_vehicle(vehicle_path(config))
        analysis, flight = self.vehicle.analysis, self.vehicle.flight
        declare = self.declare_parameter
        from_vehicle = functools.partial(declare_from_vehicle, self)
        from_vehicle("lambda_values", [float(v) for v in analysis.lambda_values],
                     descriptor("λ = q∞·A_ref of each run, N (> 0, run in increasing order)",
                                kind=DOUBLE_ARRAY))
        from_vehicle("alpha_deg", float(flight.alpha_deg),
                     descriptor("gust angle of attack α0, deg (non-zero)", kind=DOUBLE,
                                float_range=limits.ALPHA_DEG.as_tuple))
        from_vehicle("time_step", float(analysis.time_step),
                     descriptor("Δt, s", kind=DOUBLE, float_range=limits.TIME_STEP_S.as_tuple))
        from_vehicle("end_time", float(analysis.end_time),
                     descriptor("end of each run, s", kind=DOUBLE,
                                float_range=limits.END_TIME_S.as_tuple))
        from_vehicle("compare_time", float(analysis.compare_time),
                     descriptor("t_compare of the slope criterion, s (<= end_time)", kind=DOUBLE,
                                float_range=limits.COMPARE_TIME_S.as_tuple))
        from_vehicle("reference_lambda", float(flight.reference_lambda),
                     descriptor("operating λ_ref, N, for the margin", kind=DOUBLE,
                                float_range=limits.REFERENCE_LAMBDA_N.as_tuple))
        declare("method", METHODS[0],
                descriptor("time stepping: averaged, held (the paper's) or exact", kind=STRING,
                           constraints="one of " + ", ".join(METHODS)))
        declare("real_time_factor", 0.0,
                descriptor("0 = as fast as possible, 1 = wall-clock pace", kind=DOUBLE,
                           float_range=limits.REAL_TIME_FACTOR.as_tuple))
        # the paper's Fig. 5 α study, recorded with the run (one-run sweeps, run first)
        declare("alpha_study", False,
                descriptor("also run the α study: one-run sweeps before the λ sweep", kind=BOOL))
        from_vehicle("alpha_study_deg", [float(a) for a in analysis.alpha_study_deg] or [0.0],
                     descriptor("α0 of the α-study runs, deg, each at the swept λ nearest "
                                "reference_lambda (the sweep's own α0 and 0 are skipped)",
                                kind=DOUBLE_ARRAY))
        # Part of every sweep id: `launchdiv run` passes its own uuid4 so that its supervisor and
        # monitor tell its sweeps from another graph's in the same domain; empty: one per node.
        self.sweep_tag = str(declare(
            "sweep_tag", "",
            descriptor("suffix of every sweep id (empty: a uuid4 of this node)", kind=STRING,
                       read_only=True)).value) or uuid.uuid4().hex
        declare("autostart", False,
                descriptor("start a sweep as soon as the inputs are there", kind=BOOL))
        self.required_readers = tuple(
            name for name in (declare(
                "required_readers", Parameter.Type.STRING_ARRAY,
                descriptor("node names (in this namespace) whose subscriptions on run_info, "
                           "state and the auth topic must be matched before a sweep starts",
                           kind=STRING_ARRAY, read_only=True)).value or ()) if name)
        self.aero_coupling = declare_from_vehicle(
            self, "aero_coupling", self.vehicle.analysis.aero_coupling,
            descriptor("strip (each station's slopes times its incidence) or panel (the panel "
                       f"coupling's matrices from {topics.MODAL_STIFFNESS})", kind=STRING,
                       constraints="one of " + ", ".join(AERO_COUPLINGS), read_only=True))
        if self.aero_coupling not in AERO_COUPLINGS:
            raise InputError(f"aero_coupling = {self.aero_coupling!r}: must be one of "
                             f"{', '.join(AERO_COUPLINGS)}")
        self.observers = tuple(
            name for name in (declare(
                "observers", [MONITOR.name, RECORDER.name],
                descriptor("node names (in this namespace) of which at least one must be "
                           "subscribed to the state stream and matched before a sweep starts "
                           "(a sweep nobody judges or records is refused); empty: no such rule",
                           kind=STRING_ARRAY, read_only=True)).value or ()) if name)
        self.publish_clock = bool(declare(
            "publish_clock", False,
            descriptor("publish every sample's stamp on /clock (the graph's simulated time)",
                       kind=BOOL, read_only=True)).value)
        if self.publish_clock and self.get_parameter("use_sim_time").value:
            raise InputError("publish_clock = true with use_sim_time = true: the clock's source "
                             "cannot follow its own clock")
        check_sweep_values(self._values())

        self._matrices_msg: Any = None
        self.loads: StationLoads = None
        self.basis: ModalBasisLike = None
        self._frequencies_msg: Any = None
        self._modes_msg: Any = None
        self.malformed = 0
        self.sweeps_started = 0
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._stop = threading.Event()
        self._autostart_pending = bool(self.get_parameter("autostart").value)
        self._published = 0  # state samples published by this node
        self._names: list[str] = []
        self.reference: messages.ReferenceQuantities | None = None
        self._last_stamp_ns = -1  # the latest sample stamp published, ns

        self.run_info_publisher = contract_publisher(self, DiagnosticStatus, topics.RUN_INFO)
        self.state_publisher = contract_publisher(self, JointState, topics.STATE)
        self.progress_publisher = contract_publisher(self, DiagnosticStatus, topics.PROGRESS)
        self.clock_publisher = (self.create_publisher(Clock, topics.CLOCK, 1)
                                if self.publish_clock else None)
        inputs = [(topics.LOADS, self._on_loads), (topics.REFERENCE, self._on_reference),
                  (topics.FREQUENCIES, self._on_frequencies), (topics.MODES, self._on_modes)]
        if self.aero_coupling == "panel":
            inputs.append((topics.MODAL_STIFFNESS, self._on_matrices))
        for topic, callback in inputs:
            self.auth.subscribe(Float64MultiArray, topic, callback, topics.qos_profile(topic))
        self.create_service(Trigger, "~/start", self._on_start)
        # α study: the monitor follows one sweep at a time, so each one-run sweep waits for
        # its verdict before the next sweep announces itself
        self._judged: set[str] = set()
        self._judged_changed = threading.Condition()
        self.auth.subscribe(DiagnosticArray, topics.STATUS, self._on_status,
                            topics.qos_profile(topics.STATUS))
        self.add_on_set_parameters_callback(self._validate)
        self._timer = steady_timer(self, 0.02, self._maybe_autostart)
        self._waiting_logged = ""
        steady_timer(self, HEARTBEAT_PERIOD_S, self._heartbeat)

    # --- parameters ------------------------------------------------------------

    def _values(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        values = {name: self.get_parameter(name).value for name in self.PARAMETERS}
        values.update(overrides or {})
        return values

    def _validate(self, parameters: Sequence[Any]) -> SetParametersResult:
        try:
            check_sweep_values(self._values({p.name: p.value for p in parameters}))
        except InputError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    # --- inputs ------------------------------------------------------------

    def _skip(self, topic: str, err: Exception) -> None:
        self.malformed += 1
        self.get_logger().warning(f"skipped a malformed message on {topic}: {err}")

    def _on_loads(self, msg: Float64MultiArray) -> None:
        ref = self.vehicle.reference
        try:
            loads = messages.loads_from_message(
                msg, ref.diameter, ref.area, self.vehicle.flight.mach
            )
        except InputError as err:
            self._skip(topics.LOADS, err)
            return
        with self._lock:
            self.loads = loads
        self.get_logger().info(f"loads received: {loads.stations_x.size} stations")

    def _on_reference(self, msg: Float64MultiArray) -> None:
        try:
            reference = messages.reference_from_message(msg)
        except InputError as err:
            self._skip(topics.REFERENCE, err)
            return
        self.reference = reference

    def _on_frequencies(self, msg: Float64MultiArray) -> None:
        try:
            messages.frequencies_from_message(msg)
        except InputError as err:
            self._skip(topics.FREQUENCIES, err)
            return
        self._frequencies_msg = msg
        self._combine_basis()

    def _on_modes(self, msg: Float64MultiArray) -> None:
        try:
            messages.modes_from_message(msg)
        except InputError as err:
            self._skip(topics.MODES, err)
            return
        self._modes_msg = msg
        self._combine_basis()

    def _on_matrices(self, msg: Float64MultiArray) -> None:
        try:
            messages.modal_matrices_from_message(msg, [0.0])
        except InputError as err:
            self._skip(topics.MODAL_STIFFNESS, err)
            return
        with self._lock:
            self._matrices_msg = msg
        self.get_logger().info(f"panel-coupled matrices received: {msg.layout.dim[0].size} modes")

    def _matrices(self, basis: ModalBasisLike) -> Any:
        """The panel coupling's matrices of ``basis`` (None with the strip coupling); InputError
        while none of this basis has arrived."""
        if self.aero_coupling != "panel":
            return None
        if self._matrices_msg is None:
            raise InputError(f"waiting for {topics.MODAL_STIFFNESS} (aero_coupling panel)")
        matrices = messages.modal_matrices_from_message(self._matrices_msg, basis.stations_x)
        if matrices.mode_count != basis.count:
            raise InputError(f"waiting for {topics.MODAL_STIFFNESS} of the {basis.count} modes "
                             f"of the basis (it holds {matrices.mode_count})")
        return matrices

    def _combine_basis(self) -> None:
        # Frequencies and shapes arrive on two topics; a basis exists once both agree.
        if self._frequencies_msg is None or self._modes_msg is None:
            return
        try:
            basis = messages.basis_from_messages(self._frequencies_msg, self._modes_msg)
        except InputError as err:
            self.get_logger().info(f"waiting for a consistent basis: {err}")
            return
        with self._lock:
            self.basis = basis
        self.get_logger().info(f"modal basis received: {basis.count} modes")

    # --- sweeps ------------------------------------------------------------

    @property
    def running(self) -> bool:
        return self._worker is not None and self._worker.is_alive()

    def _not_ready(self) -> str | None:
        if self.loads is None:
            return f"waiting for {topics.LOADS}"
        if self.basis is None:
            return f"waiting for {topics.FREQUENCIES} and {topics.MODES}"
        if self.vehicle.analysis.aero_damping and self.reference is None:
            # the damping's flight speed is that of the Mach number the loads were solved at
            return f"waiting for {topics.REFERENCE} (the loads' Mach number)"
        try:
            self._matrices(self.basis)
        except InputError as err:
            return str(err)
        return self._missing_readers() or self._unobserved()

    def _unobserved(self) -> str | None:
        """Why no observer would see a sweep, or None when one of them is subscribed to the
        state stream and matched."""
        if not self.observers:
            return None
        namespace = self.get_namespace()
        listed = {info.node_name
                  for info in self.get_subscriptions_info_by_topic(self.state_publisher.topic_name)
                  if info.node_namespace == namespace}
        if listed & set(self.observers) and self.state_publisher.get_subscription_count() > 0:
            return None
        return (f"no {' or '.join(self.observers)} in namespace {namespace} subscribed to "
                f"{self.state_publisher.topic_name}: the samples would go unjudged and "
                "unrecorded")

    def _missing_readers(self) -> str | None:
        """Why a required reader is not ready yet, or None when each one is."""
        if not self.required_readers:
            return None
        namespace = self.get_namespace()
        publishers = [self.run_info_publisher, self.state_publisher]
        if self.auth.publisher is not None:
            publishers.append(self.auth.publisher)
        for publisher in publishers:
            topic = publisher.topic_name
            listed = {info.node_name for info in self.get_subscriptions_info_by_topic(topic)
                      if info.node_namespace == namespace}
            missing = [name for name in self.required_readers if name not in listed]
            if missing:
                return f"waiting for {', '.join(missing)} to subscribe to {topic}"
            if publisher.get_subscription_count() < len(self.required_readers):
                return f"waiting for the subscriptions on {topic} to be matched"
        return None

    def start_sweep(self) -> tuple[bool, str]:
        """Start a sweep with the current parameters; (accepted, message)."""
        if self.running:
            return False, "a sweep is already running"
        reason = self._not_ready()
        if reason is not None:
            return False, topics.START_NOT_READY + reason
        stations = self.loads.stations_x.size
        try:
            check_sweep_values(self._values(), stations)
        except InputError as err:
            return False, str(err)
        with self._lock:
            loads, basis = self.loads, self.basis
        values = self._values()
        mach = self.reference.mach if self.reference is not None else math.nan
        speed = self.vehicle.damping_speed_at(mach)
        try:
            matrices = self._matrices(basis)
        except InputError as err:
            return False, str(err)
        try:
            operators = modal_operators(basis, loads, speed, matrices)
        except InputError as err:
            return False, f"loads and modal basis disagree: {err}"
        self.sweeps_started += 1
        stamp = datetime.now(UTC).strftime("%H%M%S")
        plan = SweepPlan(
            sweep_id=f"sweep{self.sweeps_started:02d}_{stamp}_{self.sweep_tag}",
            lambda_values=tuple(sorted(float(v) for v in values["lambda_values"])),
            alpha_deg=float(values["alpha_deg"]),
            time_step=float(values["time_step"]),
            end_time=float(values["end_time"]),
            compare_time=float(values["compare_time"]),
            reference_lambda=float(values["reference_lambda"]),
            method=str(values["method"]),
            real_time_factor=float(values["real_time_factor"]),
            mach=mach,
            flight_speed=0.0 if speed is None else float(speed),
            compare_time_rule=self._compare_time_rule(float(values["compare_time"])),
        )
        self._names = topics.station_names(loads.stations_x.size)
        self._worker = threading.Thread(
            target=self._run_sweep, args=(plan, basis, loads, operators), daemon=True,
            name="launchdiv-sweep",
        )
        self._worker.start()
        return True, plan.sweep_id

    def _compare_time_rule(self, compare_time: float) -> str:
        analysis = self.vehicle.analysis
        if compare_time == float(analysis.compare_time):
            return analysis.compare_time_rule
        return "set by the compare_time parameter"

    def _run_start_stamp(self, time_step: float) -> int:
        """The start stamp of the next run, ns: the node clock now, but after the last sample."""
        now = self.get_clock().now().nanoseconds
        return max(now, self._last_stamp_ns + round(time_step * 1e9))

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        response.success, response.message = self.start_sweep()
        return response

    def _maybe_autostart(self) -> None:
        if not self._autostart_pending:
            return
        reason = self._not_ready()
        if reason is not None:
            if reason != self._waiting_logged:  # say what the start waits for, once each
                self._waiting_logged = reason
                self.get_logger().info(f"autostart: {reason}")
            return
        accepted, message = self.start_sweep()
        if accepted:
            self._autostart_pending = False
            self.get_logger().info(f"autostart: {message}")
        else:
            self._autostart_pending = False
            self.get_logger().error(f"autostart refused: {message}")

    def _heartbeat(self) -> None:
        if self.running:
            self.auth.heartbeat(topics.STATE)

    def _alpha_study(self, plan: SweepPlan) -> list[SweepPlan]:
        """One-run sweeps at λ nearest λ_ref for each α of alpha_study_deg but the sweep's."""
        lam = min(plan.lambda_values, key=lambda v: abs(v - plan.reference_lambda))
        if not self.get_parameter("alpha_study").value:
            return []
        alphas = [float(a) for a in self.get_parameter("alpha_study_deg").value]
        return [replace(plan, sweep_id=f"{plan.sweep_id}{topics.ALPHA_STUDY_TAG}{k + 1}",
                        lambda_values=(lam,), alpha_deg=a)
                for k, a in enumerate(alphas)
                if a != plan.alpha_deg and a != 0.0 and limits.ALPHA_DEG.contains(a)]

    def _on_status(self, msg: DiagnosticArray) -> None:
        try:
            sweep = messages.sweep_from_message(msg)
        except InputError:
            return
        if sweep.complete or sweep.state == topics.SWEEP_STALE:
            with self._judged_changed:
                self._judged.add(sweep.sweep_id)
                self._judged_changed.notify_all()

    def _run_sweep(self, plan: SweepPlan, basis: ModalBasisLike, loads: StationLoads,
                   operators: ModalOperators) -> None:
        try:
            for study in self._alpha_study(plan):
                if self._stop.is_set():
                    return
                samples = self._run_one(study, 0, study.lambda_values[0], basis, loads,
                                        operators)
                self._progress(topics.PROGRESS_SWEEP_DONE, study.sweep_id, "", samples, 1)
                with self._judged_changed:
                    if not self._judged_changed.wait_for(
                            lambda sid=study.sweep_id: sid in self._judged or self._stop.is_set(),
                            timeout=ALPHA_VERDICT_TIMEOUT_S):
                        self.get_logger().warning(f"{study.sweep_id}: no verdict seen")
            published = 0
            for index, lam in enumerate(plan.lambda_values):
                if self._stop.is_set():
                    self._progress(topics.PROGRESS_STOPPED, plan.sweep_id, "", published, index)
                    return
                published += self._run_one(plan, index, lam, basis, loads, operators)
            self._progress(topics.PROGRESS_SWEEP_DONE, plan.sweep_id, "", published,
                           len(plan.lambda_values))
            self.get_logger().info(
                f"{plan.sweep_id}: {len(plan.lambda_values)} runs published, {published} samples"
            )
        except Exception as err:  # a dying worker must say why, not vanish
            self.get_logger().error(f"{plan.sweep_id} failed: {type(err).__name__}: {err}")

    def _progress(self, state: str, sweep_id: str, run_id: str, samples: int, runs: int) -> None:
        self.auth.publish(self.progress_publisher, messages.progress_to_message(
            messages.Progress(state, sweep_id, run_id, samples, runs), self.vehicle.name))

    def _run_one(
        self, plan: SweepPlan, index: int, lam: float, basis: ModalBasisLike,
        loads: StationLoads, operators: ModalOperators,
    ) -> int:
        """Publish one run (its run info, then every sample); the samples published."""
        run_id = f"{plan.sweep_id}/run{index:03d}"
        start_ns = self._run_start_stamp(plan.time_step)
        info = messages.RunInfo(
            run_id=run_id,
            lambda_N=lam,
            alpha_deg=plan.alpha_deg,
            time_step_s=plan.time_step,
            end_time_s=plan.end_time,
            compare_time_s=plan.compare_time,
            sweep_id=plan.sweep_id,
            run_index=index,
            run_count=len(plan.lambda_values),
            reference_lambda_N=plan.reference_lambda,
            station_count=len(self._names),
            method=plan.method,
            real_time_factor=plan.real_time_factor,
            vehicle=self.vehicle.name,
            start_stamp_ns=start_ns,
            mach=plan.mach,
            flight_speed_m_s=plan.flight_speed,
            compare_time_rule=plan.compare_time_rule,
        )
        stepper = GustStepper(
            basis, loads, lam, math.radians(plan.alpha_deg), plan.time_step, plan.method,
            operators=operators,
        )
        # Two topics have no joint order: a monitor holds samples of a run it does not know yet.
        self.auth.publish(self.run_info_publisher, messages.run_info_to_message(info))
        steps = step_count(plan.time_step, plan.end_time)
        rate = plan.real_time_factor
        start = time.monotonic()
        names = self._names
        sample = stepper.current()
        # Serialized once per run, then only stamp and arrays are written per sample.
        encoder = messages.StateEncoder(run_id, names)
        encode, step, stopped = encoder.encode, stepper.step, self._stop.is_set
        monotonic, sleep = time.monotonic, time.sleep
        publisher = self.state_publisher
        signing = self.auth.enabled
        announce, digest = self.auth.announce, auth.digest
        batch_size = auth.MAX_DIGESTS_PER_RECORD
        tick = self._clock_tick() if self.clock_publisher is not None else None
        index = 0
        sent = 0
        slow_readers = False
        # The bytes go straight to the rclpy handle (Publisher.publish would re-check the type of
        # every sample); holding the handle keeps it alive for the run, close() stops the loop.
        with publisher.handle:
            publish = publisher.handle.publish_raw
            while index <= steps:
                # The next samples, computed ahead and announced in one record before they go.
                batch: list[tuple[float, bytes]] = []
                while index <= steps and len(batch) < batch_size:
                    if index:
                        sample = step()
                    batch.append((sample.t, encode(sample.t, sample.y, sample.ydot,
                                                   sample.alpha, start_ns)))
                    index += 1
                    if rate > 0.0 and start + sample.t / rate - monotonic() > ANNOUNCE_AHEAD_S:
                        break
                if signing:
                    announce(topics.STATE, [digest(data) for _, data in batch])
                for t, data in batch:
                    if rate > 0.0:
                        delay = start + t / rate - monotonic()
                        if delay > PACE_AHEAD_S:
                            sleep(delay)
                    elif self._published and self._published % ACK_WINDOW == 0 and \
                            not publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)) \
                            and not slow_readers:
                        slow_readers = True
                        self.get_logger().warning(
                            f"{run_id}: a reliable reader of {topics.STATE} acknowledged nothing "
                            f"for {ACK_TIMEOUT_S:g} s; the stream goes on (that reader loses "
                            "what falls out of the history)")
                    if stopped():
                        self._last_stamp_ns = start_ns + round(t * 1e9)
                        self._progress(topics.PROGRESS_STOPPED, plan.sweep_id, run_id,
                                       sent, 0)
                        return sent
                    publish(data)
                    if tick is not None:
                        tick(start_ns + round(t * 1e9))
                    self._published += 1
                    sent += 1
        self._last_stamp_ns = start_ns + round(sample.t * 1e9)
        if not np.all(np.isfinite(sample.alpha)):
            self.get_logger().warning(f"{run_id}: the response is not finite at the end")
        self._progress(topics.PROGRESS_RUN_DONE, plan.sweep_id, run_id, sent, 1)
        return sent

    def _clock_tick(self) -> Any:
        """A function publishing one stamp (ns) on /clock, as bytes (no message per sample)."""
        handle = self.clock_publisher.handle
        buffer = bytearray(_CLOCK_HEAD + bytes(_CLOCK_STAMP.size))
        pack = _CLOCK_STAMP.pack_into

        def tick(stamp_ns: int) -> None:
            pack(buffer, 4, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
            with handle:
                handle.publish_raw(bytes(buffer))

        return tick

    def close(self) -> None:
        """Stop a running sweep, then wait (bounded) for the readers to acknowledge what was
        published (called before the node is destroyed)."""
        self._stop.set()
        if self._worker is not None:
            self._worker.join(timeout=5.0)
        close_publishers(self, [self.run_info_publisher, self.state_publisher,
                                self.progress_publisher, self.auth.publisher])


def main(args: Sequence[str] | None = None) -> int:
    return run_node(StructuralResponseNode, args)


if __name__ == "__main__":
    sys.exit(main())
