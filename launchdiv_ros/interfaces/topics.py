"""The launchdiv message contract: topic names, types, QoS and field conventions.

Every node, the recorder, the replay and the offline analyzer import their names from here, so the
contract lives in one place (documented field by field in docs/interfaces.md). This module does
not import rclpy: the QoS profiles are described as plain data (:class:`QosSpec`) and turned into
``rclpy.qos.QoSProfile`` objects by :func:`qos_profile` only when a node asks for one.

Standard interfaces only:

- LOADS        std_msgs/Float64MultiArray  dims station × ``x_m,cn_alpha_per_rad,cm_alpha_per_rad``
- FREQUENCIES  std_msgs/Float64MultiArray  dim mode, rad/s
- MODES        std_msgs/Float64MultiArray  dims mode × station × ``x_m,deflection,slope``
- MODAL_STIFFNESS std_msgs/Float64MultiArray  dims mode × mode × ``stiffness,plunge`` (only
  with the panel coupling)
- RUN_INFO     diagnostic_msgs/DiagnosticStatus, one per run start
- STATE        sensor_msgs/JointState, one per time step (stamp = the run's start stamp + the
               simulated time since the gust)
- STATUS       diagnostic_msgs/DiagnosticArray, the monitor's verdicts
- UNSTABLE     std_msgs/Bool, latched
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

from launchdiv_ros.core.errors import InputError

NAMESPACE = "/launchdiv"
# The names below are the contract's names in the root namespace. Nodes create their publishers
# and subscriptions on the relative form (:func:`relative`), so a node namespace (``__ns:=/a``,
# ``launchdiv run --namespace /a``) moves the whole graph to /a/launchdiv/…; the recorder writes
# the contract's names (its namespace in the bag's custom data), so every bag reads the same.

LOADS = "/launchdiv/aero/loads"
FREQUENCIES = "/launchdiv/structure/frequencies"
MODES = "/launchdiv/structure/modes"
RUN_INFO = "/launchdiv/response/run_info"
PROGRESS = "/launchdiv/response/progress"
STATE = "/launchdiv/response/state"
STATUS = "/launchdiv/divergence/status"
UNSTABLE = "/launchdiv/divergence/unstable"

# ROS 2 type names as they appear in a bag / `ros2 topic info` (package/msg/Name).
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
DIAGNOSTIC_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
BOOL = "std_msgs/msg/Bool"
FLOAT64 = "std_msgs/msg/Float64"


# --- array layouts -------------------------------------------------------------------------
# Float64MultiArray layouts are row-major with data_offset 0; the dim labels are part of the
# contract and a message whose labels or sizes differ is malformed (logged and skipped).
LOADS_DIMS: tuple[str, str] = ("station", "x_m,cn_alpha_per_rad,cm_alpha_per_rad")
LOADS_FIELDS: tuple[str, ...] = ("x_m", "cn_alpha_per_rad", "cm_alpha_per_rad")
FREQUENCIES_DIMS: tuple[str] = ("mode",)
MODES_DIMS: tuple[str, str, str] = ("mode", "station", "x_m,deflection,slope")
MODES_FIELDS: tuple[str, ...] = ("x_m", "deflection", "slope")
# The panel coupling's generalised aerodynamic matrices per N of λ: [k, l, 0] the stiffness
# A_kl (kg⁻¹·m⁻¹), [k, l, 1] the plunge matrix H_kl (kg⁻¹; the damping is H/U∞).
MODAL_STIFFNESS_DIMS: tuple[str, str, str] = ("mode", "mode", "stiffness,plunge")
MODAL_STIFFNESS_FIELDS: tuple[str, ...] = ("stiffness", "plunge")

# --- key/value conventions ------------------------------------------------------------------
# RUN_INFO: DiagnosticStatus.values, all as decimal strings (repr of the float: exact round trip).
RUN_INFO_NAME = "launchdiv/response/run"
RUN_INFO_KEYS: tuple[str, ...] = (
    "run_id",
    "lambda_N",
    "alpha_deg",
    "time_step_s",
    "end_time_s",
    "compare_time_s",
    # so a monitor knows when a sweep is complete and how to judge the run
    "sweep_id",
    "run_index",
    "run_count",
    "reference_lambda_N",
    "station_count",
    "method",
    "real_time_factor",
    # the stamp of the run's t = 0 (ns since the epoch of the clock that timed it): a sample's
    # stamp minus this is its simulated time since the gust (absent in older bags: 0)
    "start_stamp_ns",
    "mach",
    "flight_speed_m_s",
    "compare_time_rule",
)

# PROGRESS: the response node's account of what it published, at the end of each run and sweep.
PROGRESS_NAME = "launchdiv/response/progress"
PROGRESS_RUN_DONE = "run_done"
PROGRESS_SWEEP_DONE = "sweep_done"
PROGRESS_STOPPED = "stopped"

# ~/start of the response node (std_srvs/Trigger): success with the sweep id as the message, or
# a refusal whose message says why; a refusal that only waits for the graph (inputs not yet
# latched, readers not yet matched) starts with this, so a client may try again.
START_NOT_READY = "not ready: "

# STATUS: one DiagnosticStatus per finished (or stale) run, then one for the sweep.
RUN_STATUS_PREFIX = "launchdiv/divergence/run/"
SWEEP_STATUS_PREFIX = "launchdiv/divergence/sweep/"
RUN_STATUS_KEYS: tuple[str, ...] = (
    "run_id",
    "lambda_N",
    "alpha_deg",
    "compare_time_s",
    "phi_nose_rad",
    "phi_tail_rad",
    "phi_average_rad",
    "phi_initial_rad",
    "delta_phi_rad",
    "state",
    "samples",
    "lost_samples",
)
SWEEP_STATUS_KEYS: tuple[str, ...] = (
    "sweep_id",
    "lambda_div_N",
    "margin_percent",
    "bracketed",
    "reference_lambda_N",
    "alpha_deg",
    "runs_done",
    "run_count",
    "complete",
    "state",
)
# values of the "state" key
STATE_STABLE = "stable"
STATE_UNSTABLE = "unstable"
STATE_STALE = "stale"
SWEEP_RUNNING = "running"
SWEEP_COMPLETE = "complete"
SWEEP_STALE = "stale"

# diagnostic_msgs/DiagnosticStatus levels (bytes in the message; mirrored here to avoid rclpy).
LEVEL_OK = 0
LEVEL_WARN = 1
LEVEL_ERROR = 2
LEVEL_STALE = 3


def relative(name: str) -> str:
    """A contract name as the relative ROS name nodes use (resolved in their namespace)."""
    return name.lstrip("/")


def check_namespace(namespace: str, field: str = "--namespace") -> str:
    """A ROS node namespace (``/`` or ``/a/b``: tokens of letters, digits and ``_``, not starting
    with a digit), normalized without a trailing ``/``; "" for the root. InputError otherwise."""
    import re

    text = str(namespace).strip()
    if text in ("", "/"):
        return ""
    if not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", text):
        raise InputError(f"{field} = {namespace!r}: must be / or /name[/name…] with names of "
                         "letters, digits and _ not starting with a digit")
    return text


def in_namespace(name: str, namespace: str) -> str:
    """The fully qualified form of contract ``name`` in node ``namespace`` ("" the root)."""
    return f"{namespace.rstrip('/')}{name}"


def contract_name(resolved: str, namespace: str) -> str | None:
    """The contract name of ``resolved`` (a fully qualified topic name) in ``namespace``, or
    None when it is not under that namespace."""
    prefix = namespace.rstrip("/")
    if prefix and not resolved.startswith(prefix + "/"):
        return None
    return resolved[len(prefix):]


# /clock (rosgraph_msgs/Clock): published by the response node when the graph runs on simulated
# time (its ``publish_clock``), read by every node whose ``use_sim_time`` is true. rclpy's time
# source subscribes to it by itself, so it is outside the trust rule; a namespaced graph remaps it
# into its namespace (``-r /clock:=<ns>/clock``), ROS having one /clock per name.
CLOCK = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


def station_names(count: int) -> list[str]:
    """JointState.name for ``count`` stations, nose first: station_00, station_01, …"""
    width = max(2, len(str(max(count - 1, 0))))
    return [f"station_{j:0{width}d}" for j in range(count)]


# --- QoS --------------------------------------------------------------------------------------
# STATE is published every step; a reader must hold the whole backlog a slow moment can build.
# 10,000 samples covers one second of the 10 kHz streaming benchmark.
STATE_DEPTH = 10_000
RUN_INFO_DEPTH = 100
STATUS_DEPTH = 100
PROGRESS_DEPTH = 1000
# Auth records kept per publisher for a slow or late subscriber. A node that announces each
# message on its own (the flight margin: two records a telemetry row, 2,000 a second at
# --real-time-factor 50) needs the stream's depth: with 1,000 a recorder a second behind on a
# loaded machine lost the records of a tenth of the statuses, which analyze then refused.
AUTH_DEPTH = 10_000


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as plain data (no rclpy import): reliability, durability, keep-last depth."""

    reliability: Literal["reliable", "best_effort"]
    durability: Literal["transient_local", "volatile"]
    depth: int

    @property
    def latched(self) -> bool:
        """True for transient local: a late subscriber gets the last ``depth`` samples."""
        return self.durability == "transient_local"


LATCHED = QosSpec("reliable", "transient_local", 1)
# Every contract topic is reliable and transient local: a subscriber that matches a moment late
# (a recorder, a live bridge, a monitor restarted) still receives what was published before, up to
# the depth. The response node also waits for its required readers by name before a sweep; the
# durability is the second guarantee that no sample is lost to discovery timing.
HISTORY = QosSpec("reliable", "transient_local", STATE_DEPTH)


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the contract: name, ROS type (pkg/msg/Type), QoS, the graph node that
    publishes it (``*``: every node), and what it carries."""

    name: str
    type: str
    qos: QosSpec
    publisher: str
    description: str
    # published only when the graph runs with analysis.aero_coupling panel
    only_with_panel_coupling: bool = False

    @property
    def latched(self) -> bool:
        return self.qos.latched


ANY_NODE = "*"
def make_qos(depth: int, *, reliable: bool = True, latched: bool = False) -> Any:
    """An rclpy keep-last QoSProfile (imports rclpy; call after rosenv.prepare()).

    ``latched``: transient local, so a late subscriber still gets the last ``depth`` messages.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def qos_profile(topic: str) -> Any:
    """The rclpy QoSProfile of a launchdiv topic (imports rclpy; call after rosenv.prepare())."""
    spec = TOPIC_QOS[topic]
    return make_qos(spec.depth, reliable=spec.reliability == "reliable",
                    latched=spec.durability == "transient_local")


def message_class_of_type(type_name: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type`` (or ``pkg/Type``); InputError when it is not
    a .msg interface or its package is not installed."""
    import importlib

    from launchdiv_ros.interfaces.msgdefs import split_type

    package, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise InputError(f"type = {type_name!r}: message package not installed") from None


def message_class(topic: str) -> Any:
    """The rclpy message class of a launchdiv topic (imports the message package)."""
    return message_class_of_type(TOPIC_TYPES[topic])


# --- auxiliary topics: the report from a bag alone, the 3D view, the trust rule ----------------
STRUCTURE = "/launchdiv/vehicle/structure"  # latched, published by modal_basis_node
REFERENCE = "/launchdiv/vehicle/reference"  # latched, panel_loads_node: d_ref, A_ref, Mach
# latched, panel_loads_node, with aero_coupling panel only: the modes' aerodynamic matrices
MODAL_STIFFNESS = "/launchdiv/aero/modal_stiffness"
VIZ_SURFACE = "/launchdiv/viz/surface"  # latched, viz_node: the mesh coloured by Cp
VIZ_DEFORMATION = "/launchdiv/viz/deformation"  # viz_node: the deformed axis, every step
AUTH = "/launchdiv/graph/auth"  # every node: signed digests of what it publishes, heartbeats
# latched, the supervisor of `launchdiv run --montecarlo N`: the Monte Carlo study's summary,
# the JSON document of `launchdiv montecarlo --json` (core.montecarlo.StudySummary.document())
MONTECARLO_SUMMARY = "/launchdiv/montecarlo/summary"
STRING = "std_msgs/msg/String"
# The node of `launchdiv run` itself (runtime.supervisor), which runs the study and publishes it.
SUPERVISOR_NODE = "launchdiv_run"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
# sweep_id of the α-study runs (one-run sweeps): <main sweep_id><ALPHA_STUDY_TAG><k>
ALPHA_STUDY_TAG = "_alpha"
STRUCTURE_DIMS: tuple[str, str] = (
    "station", "x_m,mass_kg,rotary_inertia_kg_m2,flexural_rigidity_aft_N_m2")
REFERENCE_DIMS: tuple[str] = ("reference_diameter_m,reference_area_m2,mach",)

# --- the flight margin: the envelope before flight, telemetry, the live margin ----------------
FLIGHT_ENVELOPE = "/launchdiv/flight/envelope"  # latched, flight_plan_node: the envelope table
FLIGHT_CONDITION = "/launchdiv/flight/condition"  # telemetry: flight time, Mach, q (JointState)
FLIGHT_STATUS = "/launchdiv/flight/status"  # flight_margin_node: one DiagnosticArray a telemetry
FLIGHT_MARGIN = "/launchdiv/flight/margin"  # flight_margin_node: the margin alone (Float64)
FLIGHT_ALARM = "/launchdiv/flight/alarm"  # latched, flight_margin_node: margin below threshold
# FLIGHT_ENVELOPE dims: point × the columns of core.flight_margin.TABLE_FIELDS
FLIGHT_ENVELOPE_DIMS: tuple[str, str] = (
    "point", "time_s,mach,dynamic_pressure_pa,propellant_fraction,lambda_N,lambda_boundary_N,"
             "lambda_div_criterion_N,transonic,reference_area_m2")
# FLIGHT_CONDITION JointState.name: each quantity by name, its value in position (any order)
FLIGHT_CONDITION_NAMES: tuple[str, ...] = ("flight_time_s", "mach", "dynamic_pressure_pa")
FLIGHT_STATUS_NAME = "launchdiv/flight/margin"
FLIGHT_STATUS_KEYS: tuple[str, ...] = (
    "state", "time_s", "mach", "mach_planned", "dynamic_pressure_pa", "propellant_fraction",
    "lambda_N", "lambda_div_N", "lambda_div_criterion_N", "margin", "margin_criterion",
    "threshold", "telemetry_stamp_ns", "received", "bad_telemetry", "stale_periods")
FLIGHT_STATE_STALE = "stale"  # no telemetry within the timeout
FLIGHT_STATE_BAD = "bad_telemetry"  # a telemetry message that breaks its rules
FLIGHT_STATE_NO_ENVELOPE = "no_envelope"  # telemetry before any envelope arrived

# --- the contract table ------------------------------------------------------------------------
# Every topic the graph publishes, once. The recorder and the live bridge subscribe to all of them
# at start; the nodes take their QoS from here; docs/interfaces.md describes each field.
CONTRACT: dict[str, TopicSpec] = {spec.name: spec for spec in (
    TopicSpec(LOADS, FLOAT64_MULTI_ARRAY, LATCHED, "panel_loads_node",
              "station load slopes C_Nα,j, C_mα,j"),
    TopicSpec(REFERENCE, FLOAT64_MULTI_ARRAY, LATCHED, "panel_loads_node",
              "the slopes' reference quantities: d_ref m, A_ref m², the Mach number"),
    TopicSpec(MODAL_STIFFNESS, FLOAT64_MULTI_ARRAY, LATCHED, "panel_loads_node",
              "panel coupling: generalised aerodynamic stiffness and plunge matrices per N of λ",
              only_with_panel_coupling=True),
    TopicSpec(FREQUENCIES, FLOAT64_MULTI_ARRAY, LATCHED, "modal_basis_node",
              "modal frequencies ω_k, rad/s"),
    TopicSpec(MODES, FLOAT64_MULTI_ARRAY, LATCHED, "modal_basis_node",
              "mode shapes y_jk, ψ_jk"),
    TopicSpec(STRUCTURE, FLOAT64_MULTI_ARRAY, LATCHED, "modal_basis_node",
              "the lumped structure: x, m, J, EI"),
    TopicSpec(RUN_INFO, DIAGNOSTIC_STATUS,
              QosSpec("reliable", "transient_local", RUN_INFO_DEPTH),
              "structural_response_node", "one per run start"),
    TopicSpec(STATE, JOINT_STATE, HISTORY, "structural_response_node",
              "one sample per time step"),
    TopicSpec(PROGRESS, DIAGNOSTIC_STATUS,
              QosSpec("reliable", "transient_local", PROGRESS_DEPTH),
              "structural_response_node", "the end of each run and sweep, with its sample count"),
    TopicSpec(STATUS, DIAGNOSTIC_ARRAY, QosSpec("reliable", "transient_local", STATUS_DEPTH),
              "divergence_monitor_node", "verdicts of the runs and the sweep"),
    # The flag's history (its value at the monitor's start and every change since), not only its
    # last value: a recorder that matches late still records every change.
    TopicSpec(UNSTABLE, BOOL, QosSpec("reliable", "transient_local", STATUS_DEPTH),
              "divergence_monitor_node", "True once a run of the sweep is unstable"),
    TopicSpec(VIZ_SURFACE, MARKER_ARRAY, LATCHED, "viz_node", "the mesh coloured by Cp"),
    TopicSpec(VIZ_DEFORMATION, MARKER_ARRAY, HISTORY, "viz_node", "the deformed axis"),
    TopicSpec(FLIGHT_ENVELOPE, FLOAT64_MULTI_ARRAY, LATCHED, "flight_plan_node",
              "the flight envelope: λ_div along the planned flight"),
    TopicSpec(FLIGHT_CONDITION, JOINT_STATE, HISTORY, "flight_plan_node",
              "telemetry: flight time, Mach number, dynamic pressure"),
    TopicSpec(FLIGHT_STATUS, DIAGNOSTIC_ARRAY, HISTORY, "flight_margin_node",
              "the live margin (or why none), one per telemetry message and stale period"),
    TopicSpec(FLIGHT_MARGIN, FLOAT64, HISTORY, "flight_margin_node",
              "the live margin λ_div/λ − 1 alone, for plotting tools"),
    # every change of the alarm, as for UNSTABLE
    TopicSpec(FLIGHT_ALARM, BOOL, QosSpec("reliable", "transient_local", STATUS_DEPTH),
              "flight_margin_node", "True once the live margin fell below the threshold"),
    TopicSpec(AUTH, DIAGNOSTIC_STATUS, QosSpec("reliable", "transient_local", AUTH_DEPTH),
              ANY_NODE, "signed digests of every published message, heartbeats"),
    TopicSpec(MONTECARLO_SUMMARY, STRING, LATCHED, SUPERVISOR_NODE,
              "the Monte Carlo study's summary (JSON) of launchdiv run --montecarlo N"),
)}
# The divergence contract proper (what a run is judged from), and the topics beside it.
TOPIC_TYPES: dict[str, str] = {name: CONTRACT[name].type for name in (
    LOADS, FREQUENCIES, MODES, RUN_INFO, STATE, STATUS, UNSTABLE)}
TOPICS: tuple[str, ...] = tuple(TOPIC_TYPES)
AUX_TOPIC_TYPES: dict[str, str] = {name: spec.type for name, spec in CONTRACT.items()
                                   if name not in TOPIC_TYPES}
TOPIC_QOS: dict[str, QosSpec] = {name: spec.qos for name, spec in CONTRACT.items()}


def published_by(node: str) -> tuple[str, ...]:
    """The contract topics ``node`` publishes (the auth topic included)."""
    return tuple(name for name, spec in CONTRACT.items()
                 if spec.publisher in (node, ANY_NODE))


def expected_topics(nodes: Iterable[str], aero_coupling: str = "strip") -> tuple[str, ...]:
    """The contract topics a graph of ``nodes`` publishes with ``aero_coupling`` (strip or
    panel): a run's bag must hold a message on each."""
    names = set(nodes)
    return tuple(name for name, spec in CONTRACT.items()
                 if (spec.publisher in names or spec.publisher == ANY_NODE)
                 and (aero_coupling == "panel" or not spec.only_with_panel_coupling))
