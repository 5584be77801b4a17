"""Bringing the launchdiv graph up: the nodes of launchdiv_ros.nodes.registry.

Two ways, one parameter set (:func:`graph_parameters`, the same node names and keys as
config/params.yaml):

- :class:`ProcessGraph` (the default, as a launch file would): each node its own process,
  ``python -m launchdiv_ros.nodes.<node>`` with a generated ``--params-file``, its output in
  ``<log_dir>/<node>.log`` (``launchdiv run``: ``<out>/logs/``, so nothing is left elsewhere).
  Each child runs in its own session (a Ctrl-C at the terminal reaches only the parent, which
  stops the nodes in order: the computing nodes, then the recorder) and is asked to die with its
  parent ($LAUNCHDIV_PARENT_PID, see nodes._base.die_with_parent), so a parent killed outright
  leaves no node behind. :meth:`ProcessGraph.dead` names a node that exited and its exit code.
- :class:`InProcessGraph` (``--single-process``): every node in this process, spun by one
  MultiThreadedExecutor on a background thread.

Both hand every node the graph key (interfaces.auth): in the environment of a child, as a keyword
to an in-process node; and both start every node in the graph's ``namespace`` (every launchdiv
topic name is relative, so the namespace moves the whole graph; /clock is remapped into it too,
ROS having one /clock per name). Both need the ROS environment
(:func:`launchdiv_ros.interfaces.rosenv.prepare`).
"""

from __future__ import annotations

import inspect
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from launchdiv_ros.interfaces import auth, rosenv
from launchdiv_ros.nodes.registry import (
    FLIGHT_MARGIN,
    FLIGHT_PLAN,
    FOXGLOVE_BRIDGE,
    NODES,
    RECORDER,
    RESPONSE,
    NodeSpec,
)

RECORDER_OUT_PARAMETER = "out_dir"
STOP_TIMEOUT_S = 15.0  # beyond a node's own flush bound (nodes._base.FLUSH_TIMEOUT_S)
PARENT_PID_ENV = "LAUNCHDIV_PARENT_PID"
SOLUTION_DIR_ENV = "LAUNCHDIV_SOLUTION_DIR"  # core.aero.solver.SOLUTION_DIR_ENV
SOLUTION_DIR = "solutions"  # <log_dir>/solutions/, while the graph runs


@dataclass(frozen=True)
class NodeExit:
    """A node that is no longer running: its name and exit code (negative: killed by a signal)."""

    name: str
    code: int

    def describe(self) -> str:
        if self.code < 0:
            try:
                how = f"killed by {signal.Signals(-self.code).name}"
            except ValueError:
                how = f"killed by signal {-self.code}"
            return f"node {self.name} died ({how}, exit code {self.code})"
        return f"node {self.name} exited with code {self.code}"


def graph_parameters(
    config: str,
    out_dir: str | None,
    *,
    lambda_values: Sequence[float] | None = None,
    alpha_deg: float | None = None,
    real_time_factor: float | None = None,
    resolution: str | None = None,
    stale_timeout: float | None = None,
    sweep_tag: str | None = None,
    live_bridge: bool = False,
    aero_coupling: str | None = None,
    mach: float | None = None,
    sim_time: bool = False,
    autostart: bool = True,
    alpha_study: bool = True,
    trajectory: str | None = None,
    envelope_points: int | None = None,
    mach_step: float | None = None,
    alarm_threshold: float | None = None,
    telemetry_timeout: float | None = None,
) -> dict[str, dict[str, Any]]:
    """Parameters of every node of a run, keyed by node name (None values are left out).

    Only what the caller overrides is passed: every value the vehicle file holds (Mach number,
    λ sweep, α0, times, λ_ref, mode count) is left to the nodes, which read it from ``config``,
    so the vehicle file stays the one source of truth.

    The response node autostarts once every stream reader of the graph (the registry's
    ``stream_reader`` nodes it starts, and with ``live_bridge`` the bridge this process runs) has
    its subscriptions matched, by name. ``sweep_tag`` (a uuid4 hex) goes into every sweep id of the
    response node, and the monitor follows only sweeps holding it. ``mach``: the loads' Mach
    number instead of the vehicle file's (the panel and viz nodes solve at it; the response takes
    it from the loads' reference topic). ``sim_time``: the response publishes /clock and every
    other node follows it (``use_sim_time``). ``autostart`` False: the sweep waits for ``~/start``.
    ``aero_coupling`` (strip or panel) overrides the vehicle file's for the panel-loads and the
    response node together.
    """
    flight_mach = None if mach is None else float(mach)
    parameters: dict[str, dict[str, Any]] = {
        "panel_loads_node": {"config": config, "resolution": resolution, "mach": flight_mach,
                             "aero_coupling": aero_coupling},
        "modal_basis_node": {"config": config},
        "structural_response_node": {
            "config": config,
            "lambda_values": None if lambda_values is None else [float(v) for v in lambda_values],
            "alpha_deg": None if alpha_deg is None else float(alpha_deg),
            "real_time_factor": None if real_time_factor is None else float(real_time_factor),
            "autostart": autostart,
            "alpha_study": alpha_study,  # the report's Fig. 5 from the bag
            "sweep_tag": sweep_tag,
            "aero_coupling": aero_coupling,
        },
        "divergence_monitor_node": {"stale_timeout": stale_timeout, "sweep_tag": sweep_tag},
        "viz_node": {"config": config, "resolution": resolution, "mach": flight_mach},
    }
    if trajectory is not None:
        parameters[FLIGHT_PLAN.name] = {
            "config": config, "trajectory": str(trajectory),
            "points": None if envelope_points is None else int(envelope_points),
            "resolution": resolution,
            "mach_step": None if mach_step is None else float(mach_step),
            "real_time_factor": None if real_time_factor is None else float(real_time_factor)}
        parameters[FLIGHT_MARGIN.name] = {
            "alarm_threshold": None if alarm_threshold is None else float(alarm_threshold),
            "telemetry_timeout": None if telemetry_timeout is None else float(telemetry_timeout)}
    if out_dir is not None:
        parameters[RECORDER.name] = {RECORDER_OUT_PARAMETER: str(out_dir)}
    if sim_time:
        for name, values in parameters.items():
            if name == RESPONSE.name:
                values["publish_clock"] = True
            else:
                values["use_sim_time"] = True
    extra_readers = [FOXGLOVE_BRIDGE] if live_bridge else []
    readers = [spec.name for spec in NODES if spec.stream_reader and spec.name in parameters]
    parameters[RESPONSE.name]["required_readers"] = [*readers, *extra_readers]
    # Those that outlive the computing nodes must have everything before a node goes.
    outliving = [RECORDER.name] if RECORDER.name in parameters else []
    for spec in NODES:
        if spec.name in parameters and not spec.recorder and outliving + list(extra_readers):
            parameters[spec.name]["flush_readers"] = [*outliving, *extra_readers]
    return {
        node: {k: v for k, v in values.items() if v is not None}
        for node, values in parameters.items()
    }


def params_file_document(parameters: dict[str, dict[str, Any]],
                         namespace: str = "") -> dict[str, Any]:
    """The ``--params-file`` YAML document of :func:`graph_parameters` for nodes in
    ``namespace`` (a params file's bare node name means the root namespace, so the sections of a
    namespaced graph carry its fully qualified node names)."""
    return {f"{namespace}/{node}" if namespace else node: {"ros__parameters": values}
            for node, values in parameters.items()}


def _nodes(parameters: dict[str, dict[str, Any]]) -> list[NodeSpec]:
    return [spec for spec in NODES if spec.name in parameters]


def namespace_arguments(namespace: str) -> list[str]:
    """ROS arguments that start a node in ``namespace`` ("" the root), its /clock with it."""
    if not namespace:
        return []
    return ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock"]


class ProcessGraph:
    """Each node its own process; output to ``<log_dir>/<node>.log``. ``graph_key``: the key
    every node signs and verifies with (None: a fresh one)."""

    def __init__(self, parameters: dict[str, dict[str, Any]], env: dict[str, str] | None = None,
                 *, log_dir: str | os.PathLike[str], graph_key: bytes | None = None,
                 namespace: str = "") -> None:
        rosenv.prepare()
        self.parameters = parameters
        self.namespace = namespace
        self.graph_key = graph_key if graph_key is not None else auth.new_key()
        self.env = dict(os.environ if env is None else env)
        self.env[auth.KEY_ENV] = auth.key_to_text(self.graph_key)
        self.env[PARENT_PID_ENV] = str(os.getpid())
        # The caller's folder (no temporary one: nothing may be left behind outside the run).
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        # The panel-loads and viz nodes solve the same panel problem: the first one's solution
        # is kept here for the second (core.aero.solver), and removed with the graph.
        self.solution_dir = self.log_dir / SOLUTION_DIR
        self.env[SOLUTION_DIR_ENV] = str(self.solution_dir)
        self.processes: dict[str, subprocess.Popen] = {}
        self._logs: list[Any] = []
        self.stopping = False
        self.stop_times: dict[str, float] = {}  # epoch s each group was stopped (a timeline)

    def start(self) -> None:
        params_file = self.log_dir / "params.yaml"
        params_file.write_text(yaml.safe_dump(params_file_document(self.parameters,
                                                                   self.namespace)))
        # The recorder first: the sooner it is up, the sooner the sweep may start.
        order = sorted(_nodes(self.parameters), key=lambda spec: not spec.recorder)
        for spec in order:
            log = open(self.log_dir / f"{spec.name}.log", "w")  # noqa: SIM115 (the child's)
            self._logs.append(log)
            # Own session: the terminal's Ctrl-C reaches the parent only, which stops the graph
            # in order (a recorder stopped before the last samples would lose them).
            self.processes[spec.name] = subprocess.Popen(
                [sys.executable, "-m", f"launchdiv_ros.nodes.{spec.module}", "--ros-args",
                 "--params-file", str(params_file), *namespace_arguments(self.namespace)],
                env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)

    def dead(self) -> list[NodeExit]:
        """Nodes that have exited (any code) while the graph was meant to run."""
        return [
            NodeExit(name, code)
            for name, process in self.processes.items()
            if (code := process.poll()) is not None
        ]

    def log_tail(self, name: str, lines: int = 15) -> str:
        path = self.log_dir / f"{name}.log"
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> dict[str, int]:
        """SIGINT the computing nodes, then the recorder (so it records their last messages and
        finishes the bag); escalate to SIGTERM / SIGKILL past ``timeout``. Exit codes by name."""
        self.stopping = True
        compute = [n for n in self.processes if n != RECORDER.name]
        for label, group in (("compute_stopped", compute),
                             ("recorder_stopped",
                              [n for n in self.processes if n == RECORDER.name])):
            self._stop_group(group, timeout)
            self.stop_times[label] = time.time()
        for log in self._logs:
            log.close()
        shutil.rmtree(self.solution_dir, ignore_errors=True)
        return {name: p.returncode for name, p in self.processes.items()}

    def _stop_group(self, names: list[str], timeout: float) -> None:
        running = [self.processes[n] for n in names if self.processes[n].poll() is None]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            for process in running:
                if process.poll() is None:
                    process.send_signal(sig)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and any(p.poll() is None for p in running):
                time.sleep(0.02)
            running = [p for p in running if p.poll() is None]
            if not running:
                return


class InProcessGraph:
    """Every node in this process, one MultiThreadedExecutor on a background thread.

    A node whose class cannot take ``parameter_overrides`` (the recorder, if so) runs as a child
    process instead, through a :class:`ProcessGraph` of its own.
    """

    def __init__(self, parameters: dict[str, dict[str, Any]], context: Any,
                 env: dict[str, str] | None = None, *,
                 log_dir: str | os.PathLike[str], graph_key: bytes | None = None,
                 namespace: str = "") -> None:
        self.parameters = parameters
        self.context = context
        self.namespace = namespace
        self.graph_key = graph_key if graph_key is not None else auth.new_key()
        self.nodes: dict[str, Any] = {}
        self.children: ProcessGraph | None = None
        self._env, self._log_dir = env, log_dir
        self._thread: threading.Thread | None = None
        self._executor: Any = None
        self._error: BaseException | None = None
        self.stopping = False

    def start(self) -> None:
        import importlib

        from rclpy.executors import MultiThreadedExecutor
        from rclpy.parameter import Parameter

        child_parameters: dict[str, dict[str, Any]] = {}
        self._executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        for spec in _nodes(self.parameters):
            module = importlib.import_module(f"launchdiv_ros.nodes.{spec.module}")
            cls = getattr(module, spec.class_name)
            accepts = inspect.signature(cls.__init__).parameters
            if not any(p.kind is p.VAR_KEYWORD for p in accepts.values()):
                child_parameters[spec.name] = self.parameters[spec.name]
                continue
            overrides = [Parameter(k, value=v) for k, v in self.parameters[spec.name].items()]
            arguments = namespace_arguments(self.namespace)
            node = cls(context=self.context, parameter_overrides=overrides,
                       graph_key=self.graph_key, namespace=self.namespace or None,
                       cli_args=["--ros-args", *arguments] if arguments else None)
            self.nodes[spec.name] = node
            self._executor.add_node(node)
        if child_parameters:
            self.children = ProcessGraph(child_parameters, self._env, log_dir=self._log_dir,
                                         graph_key=self.graph_key, namespace=self.namespace)
            self.children.start()
        self._thread = threading.Thread(target=self._spin, name="launchdiv-graph", daemon=True)
        self._thread.start()

    def add_node(self, node: Any) -> None:
        """Spin another node (the CLI's supervisor) on the graph's executor."""
        self._executor.add_node(node)

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except BaseException as err:  # reported by dead()
            if not self.stopping:
                self._error = err

    def dead(self) -> list[NodeExit]:
        out = list(self.children.dead()) if self.children is not None else []
        if self._thread is not None and not self._thread.is_alive() and not self.stopping:
            out.append(NodeExit("executor", 1))
        return out

    def log_tail(self, name: str, lines: int = 15) -> str:
        if self.children is not None and name in self.children.processes:
            return self.children.log_tail(name, lines)
        return repr(self._error) if self._error else ""

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> dict[str, int]:
        self.stopping = True
        codes: dict[str, int] = {}
        for name, node in self.nodes.items():
            if name == RECORDER.name:
                continue
            close = getattr(node, "close", None)
            if close is not None:
                close()
        if self.children is not None:
            codes.update(self.children.stop(timeout))
        recorder = self.nodes.get(RECORDER.name)
        if recorder is not None and hasattr(recorder, "drain"):
            recorder.drain()  # the executor still spins it: what is on its way gets recorded
        if recorder is not None:
            for method in ("finish", "close"):
                if hasattr(recorder, method):
                    getattr(recorder, method)()
                    break
        if self._executor is not None:
            for node in self.nodes.values():
                self._executor.remove_node(node)
            self._executor.shutdown(timeout_sec=timeout)
        # the spinning thread ends before any node goes: a callback running on a node being
        # destroyed would fail
        if self._thread is not None:
            self._thread.join(timeout=timeout)
        for name, node in self.nodes.items():
            node.destroy_node()
            codes[name] = 0
        return codes
