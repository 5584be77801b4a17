"""Supervising a launchdiv graph from the command's own process.

:class:`Domain` is this process on the graph's ROS domain: an rclpy context, the supervisor node
(:class:`Supervisor`: the monitor's statuses and the latched inputs, through the trust rule) and
its executor; it joins the domain before the graph starts, since discovering what already runs
there takes the longest. :func:`run_graph` starts the nodes, watches for another launchdiv graph
(:class:`GraphWatch`), dead nodes and the timeout, waits for the verdict and the inputs the report
needs, stops the graph in order (a further Ctrl-C cannot interrupt the stop: :class:`StopShield`)
and says how it went (:class:`GraphRun`).
"""

from __future__ import annotations

import contextlib
import io
import signal
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.interfaces import messages, topics
from launchdiv_ros.nodes.registry import NODES, RECORDER, RESPONSE

# A graph already running in the domain is seen within this long after the supervisor joined
# (measured ~1.6 s: participant discovery plus the ROS node-name exchange), s. The watch overlaps
# the graph's own start-up, so it costs no wall time.
DISCOVERY_WAIT_S = 3.0
SURFACE_WAIT_S = 30.0  # longest wait for /launchdiv/viz/surface after the verdict, s
# Without a heartbeat of the response for this long, it is not streaming any more, s.
STREAM_SILENCE_S = 2.0


SUPERVISOR_NAME = topics.SUPERVISOR_NODE
# The latched inputs a run's boundary is computed from; the last only with the panel coupling.
INPUT_TOPICS = (topics.LOADS, topics.FREQUENCIES, topics.MODES, topics.MODAL_STIFFNESS)
# Longest wait for the recorder to acknowledge the study's summary before the graph stops, s.
SUMMARY_FLUSH_S = 10.0


class Supervisor:
    """A small node of this command: keeps the monitor's latest status of this run's sweeps
    (those whose id holds ``sweep_tag``) and the latched loads and modal basis, each accepted
    only when the graph announced it (interfaces.auth, with ``graph_key``)."""

    def __init__(self, context: Any, sweep_tag: str = "", graph_key: bytes | None = None,
                 namespace: str = "") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from std_msgs.msg import Float64MultiArray
        from visualization_msgs.msg import MarkerArray

        from launchdiv_ros.interfaces.graph_auth import GraphAuth

        self.node = rclpy.create_node(SUPERVISOR_NAME, context=context,
                                      namespace=namespace or None)
        self.auth = GraphAuth(self.node, graph_key)
        self.sweep_tag = sweep_tag
        self.foreign = 0  # statuses of another graph's sweeps, ignored
        self.latest: messages.SweepVerdict | None = None
        self.statuses: dict[str, messages.SweepVerdict] = {}  # sweep id -> its latest status
        self.auth.subscribe(DiagnosticArray, topics.STATUS, self._on_status,
                            topics.qos_profile(topics.STATUS))
        # the latched LOADS, FREQUENCIES, MODES messages (and MODAL_STIFFNESS with the panel
        # coupling)
        self.inputs: dict[str, Any] = {}
        for topic in INPUT_TOPICS:
            self.auth.subscribe(
                Float64MultiArray, topic,
                lambda msg, topic=topic: self.inputs.__setitem__(topic, msg),
                topics.qos_profile(topic))
        self.surface = False
        self.auth.subscribe(MarkerArray, topics.VIZ_SURFACE, self._on_surface,
                            topics.qos_profile(topics.VIZ_SURFACE))
        # the live margin's account: telemetry messages the flight-margin node has taken
        self.flight_received = 0
        self.flight_statuses = 0
        self.auth.subscribe(DiagnosticArray, topics.FLIGHT_STATUS, self._on_flight_status,
                            topics.qos_profile(topics.FLIGHT_STATUS))
        self.streamed: dict[str, messages.Progress] = {}  # sweep id -> its end, as published
        self.auth.subscribe(DiagnosticStatus, topics.PROGRESS, self._on_progress,
                            topics.qos_profile(topics.PROGRESS))
        self.summary_publisher: Any = None

    def publish_summary(self, text: str) -> None:
        """Publish a Monte Carlo study's summary document (JSON ``text``), latched and signed
        like every message of the graph, on the graph's relative montecarlo/summary."""
        from std_msgs.msg import String

        if self.summary_publisher is None:
            self.summary_publisher = self.node.create_publisher(
                String, topics.relative(topics.MONTECARLO_SUMMARY),
                topics.qos_profile(topics.MONTECARLO_SUMMARY))
        self.auth.publish(self.summary_publisher, String(data=text))

    def flush_summary(self, readers: Sequence[str], timeout_s: float = SUMMARY_FLUSH_S
                      ) -> list[str]:
        """Wait (bounded) until ``readers`` (the recorder) matched and acknowledged the summary
        and its auth record; what was still missing, in words."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        namespace = self.node.get_namespace()
        missing: list[str] = []
        for publisher in (self.summary_publisher, self.auth.publisher):
            if publisher is None:
                continue
            waiting: list[str] = list(readers)
            while waiting and time.monotonic() < deadline:
                listed = [info.node_name for info in
                          self.node.get_subscriptions_info_by_topic(publisher.topic_name)
                          if info.node_namespace == namespace]
                waiting = [name for name in readers if name not in listed]
                if waiting:
                    time.sleep(0.02)
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(seconds=left)):
                waiting.append("acknowledgements")
            if waiting:
                missing.append(f"{publisher.topic_name}: {', '.join(waiting)}")
        return missing

    def _on_progress(self, msg: Any) -> None:
        try:
            progress = messages.progress_from_message(msg)
        except InputError as err:
            self.node.get_logger().warning(f"skipped a progress message: {err}")
            return
        if progress.state != topics.PROGRESS_RUN_DONE:
            self.streamed[progress.sweep_id] = progress

    def _on_flight_status(self, msg: Any) -> None:
        from launchdiv_ros.interfaces.flight import margin_status_from_message

        try:
            status = margin_status_from_message(msg)
        except InputError as err:
            self.node.get_logger().warning(f"skipped a flight status: {err}")
            return
        self.flight_statuses += 1
        self.flight_received = max(self.flight_received, status.received)

    def response_alive(self, within_s: float) -> bool:
        """True when the response node sent a heartbeat in the last ``within_s`` seconds."""
        seen = self.auth.heartbeats.get(RESPONSE.name)
        return seen is not None and time.monotonic() - seen <= within_s

    def _on_surface(self, msg: Any) -> None:
        self.surface = True

    def _on_status(self, msg: Any) -> None:
        try:
            status = messages.sweep_from_message(msg)
        except InputError as err:
            self.node.get_logger().warning(f"skipped a status: {err}")
            return
        if self.sweep_tag and self.sweep_tag not in status.sweep_id:
            self.foreign += 1
            return
        self.latest = status
        self.statuses[status.sweep_id] = status

    @property
    def final(self) -> messages.SweepVerdict | None:
        status = self.latest
        if status is not None and status.state == topics.SWEEP_STALE:
            return status
        # the α-study runs are one-run sweeps recorded before the λ sweep: not the end
        if status is not None and status.complete and \
                topics.ALPHA_STUDY_TAG not in status.sweep_id:
            return status
        return None


class StopShield:
    """While the graph is being stopped, a further Ctrl-C must not interrupt the stop (the
    recorder would be left running, its bag unfinished): it is noted and said, nothing more."""

    def __init__(self) -> None:
        self.previous: Any = None
        self.presses = 0

    def __enter__(self) -> StopShield:
        def note(_signum: int, _frame: Any) -> None:
            self.presses += 1
            if self.presses == 1:
                print("launchdiv: run: stopping the graph and finishing the bag; please wait",
                      file=sys.stderr, flush=True)

        self.previous = signal.signal(signal.SIGINT, note)
        return self

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGINT, self.previous)


def graph_node_names(parameters: dict[str, dict[str, Any]]) -> dict[str, int]:
    """How many times this run starts each launchdiv graph node name: the supervisor and the
    nodes of ``parameters`` once each, every other launchdiv name zero times."""
    names = {spec.name: int(spec.name in parameters) for spec in NODES}
    names[SUPERVISOR_NAME] = 1
    return names


def foreign_graph_nodes(seen: Sequence[str], started: dict[str, int]) -> list[str]:
    """The launchdiv graph node names listed in ``seen`` more often than this run started them
    (``started``, from :func:`graph_node_names`), sorted; [] when the domain holds no other graph.

    Node names are not unique across graphs: the ROS graph lists every node, so two
    ``structural_response_node`` entries when this run started one mean another graph."""
    return sorted(name for name, ours in started.items() if seen.count(name) > ours)


class GraphWatch:
    """Watches the ROS graph for another launchdiv graph in this run's namespace while its own
    graph starts (graphs in other namespaces share the domain without meeting: every launchdiv
    name is relative).

    The watch lasts DISCOVERY_WAIT_S after the supervisor joined the domain (an existing graph
    is discovered within it) and, past that, until every node this run started has been seen and
    the first status of its own sweep has arrived: a foreign node of the same name as one of
    ours not yet discovered counts once, so the watch must not end before ours are listed too.
    Past the watch, a graph that starts later is that graph's to refuse, not this run's."""

    def __init__(self, node: Any, started: dict[str, int], since: float,
                 wait_s: float = DISCOVERY_WAIT_S) -> None:
        self.node = node
        self.started = started
        self.end = since + wait_s
        self.open = True
        self._all_seen = False

    def poll(self, own_status: bool, verdict: bool = False) -> list[str]:
        """The foreign node names seen now ([] once the watch is over); ``own_status``: a status
        of this run's sweep has arrived; ``verdict``: its final one (every node of this run was
        up long before, so the watch ends at DISCOVERY_WAIT_S whatever has been listed)."""
        if not self.open:
            return []
        namespace = self.node.get_namespace()
        names = [name for name, ns in self.node.get_node_names_and_namespaces()
                 if ns == namespace]
        foreign = foreign_graph_nodes(names, self.started)
        if foreign:
            return foreign
        self._all_seen = self._all_seen or all(
            names.count(name) >= ours for name, ours in self.started.items())
        if time.monotonic() >= self.end and (verdict or (self._all_seen and own_status)):
            self.open = False
        return []


class Domain:
    """This process on the graph's ROS domain ``domain_id``: an rclpy context (no signal handler:
    Ctrl-C reaches the caller as KeyboardInterrupt), the :class:`Supervisor` of the sweeps
    tagged ``sweep_tag`` verifying with ``graph_key`` in the graph's ``namespace``, and an
    executor spinning it."""

    def __init__(self, domain_id: int, sweep_tag: str, graph_key: bytes,
                 namespace: str = "") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.joined = time.monotonic()
        self.joined_epoch = time.time()
        self.namespace = namespace
        self.supervisor = Supervisor(self.context, sweep_tag, graph_key, namespace)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.supervisor.node)
        self._closed = False

    def spin_once(self, timeout_s: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        import rclpy

        if self._closed:
            return
        self._closed = True
        self.executor.remove_node(self.supervisor.node)
        self.supervisor.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _publish_study(domain: Domain, nodes: Any, parameters: dict[str, dict[str, Any]],
                   study: Future[str], deadline: float, timeout_s: float, run: GraphRun) -> None:
    """Wait for the study (the graph kept up, its nodes watched), publish its summary and flush
    it to the recorder; a study that raised or did not end in time fails the run."""
    while not study.done():
        domain.spin_once()
        dead = nodes.dead()
        if dead:
            run.failure = "; ".join(d.describe() for d in dead)
            run.outcome = "failed"
            return
        if time.monotonic() > deadline:
            run.failure = f"the Monte Carlo study did not end within --timeout {timeout_s:g} s"
            run.outcome = "failed"
            return
    error = study.exception()
    if error is not None:
        run.failure = f"the Monte Carlo study failed: {type(error).__name__}: {error}"
        run.outcome = "failed"
        return
    domain.supervisor.publish_summary(study.result())
    readers = [RECORDER.name] if RECORDER.name in parameters else []
    end = time.monotonic() + SUMMARY_FLUSH_S
    missing = domain.supervisor.flush_summary(readers)
    while missing and time.monotonic() < end:  # the executor delivers the acknowledgements
        domain.spin_once()
        missing = domain.supervisor.flush_summary(readers, 0.2)
    run.summary_published = not missing
    if missing:
        run.failure = "the recorder did not acknowledge the Monte Carlo summary: " + \
            "; ".join(missing)
        run.outcome = "failed"


@dataclass
class GraphRun:
    """How a supervised graph run went. ``outcome``: ``complete`` (a final verdict: complete or
    stale), ``failed`` (a node died, the timeout), ``interrupted`` (Ctrl-C) or ``refused``
    (another launchdiv graph in the domain: ``foreign`` names it); ``failure``: why, in words;
    ``inputs``: the latched loads, frequencies and modes the runs used; ``exits``: the nodes'
    exit codes; ``wall_s``: from joining the domain to the stop; ``timeline``: when each stage
    was reached (epoch s: joined, nodes_started, first_status, verdict, streamed, inputs,
    stop_begin, stop_end), for the benchmark's breakdown."""

    outcome: str
    final: messages.SweepVerdict | None
    inputs: dict[str, Any] = field(default_factory=dict)
    exits: dict[str, int] = field(default_factory=dict)
    failure: str = ""
    foreign: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    summary_published: bool = False
    timeline: dict[str, float] = field(default_factory=dict)


def run_graph(domain: Domain, nodes: Any, parameters: dict[str, dict[str, Any]], *,
              timeout_s: float, progress: Callable[[int, int], None] | None = None,
              on_stop: Sequence[Callable[[], None]] = (), flight_rows: int = 0,
              aero_coupling: str = "strip", study: Future[str] | None = None) -> GraphRun:
    """Start ``nodes`` (a ProcessGraph or an InProcessGraph of ``parameters``), supervise the
    sweep until its final verdict, stop the graph in order, then run ``on_stop`` (the live
    bridge's stop). ``progress(done, total)``: the λ sweep's runs judged. ``flight_rows``: the
    telemetry rows the flight plan plays; the graph stops only once the flight-margin node has
    taken that many (each gets its status). ``aero_coupling``: the graph's (with panel the
    panel-coupled matrices are one more input to wait for). ``study``: a Monte Carlo study
    running beside the graph (its summary's JSON text): once the sweep is done the graph waits
    for it (within the timeout), publishes the summary latched and lets the recorder
    acknowledge it before anything stops."""
    supervisor = domain.supervisor
    wanted_inputs = len(INPUT_TOPICS) - (0 if aero_coupling == "panel" else 1)
    watch = GraphWatch(supervisor.node, graph_node_names(parameters), domain.joined)
    run = GraphRun("complete", None)
    mark = run.timeline
    mark["joined"] = domain.joined_epoch
    try:
        nodes.start()
        mark["nodes_started"] = time.time()
        deadline = domain.joined + timeout_s
        while supervisor.final is None or watch.open:
            domain.spin_once()
            if supervisor.latest is not None:
                mark.setdefault("first_status", time.time())
            if supervisor.final is not None:
                mark.setdefault("verdict", time.time())
            run.foreign = watch.poll(own_status=supervisor.latest is not None,
                                     verdict=supervisor.final is not None)
            if run.foreign:
                run.outcome = "refused"
                break
            latest = supervisor.latest
            if progress is not None and latest is not None and \
                    topics.ALPHA_STUDY_TAG not in latest.sweep_id:
                progress(latest.runs_done, max(latest.run_count, 1))
            dead = nodes.dead()
            if dead:
                run.failure = "; ".join(d.describe() for d in dead)
                for d in dead:
                    tail = nodes.log_tail(d.name)
                    if tail:
                        run.failure += f"\n--- last lines of {d.name} ---\n{tail}"
                run.outcome = "failed"
                break
            if time.monotonic() > deadline:
                run.failure = f"no final verdict within --timeout {timeout_s:g} s"
                run.outcome = "failed"
                break
        # The verdict comes at t_compare; the response still streams the rest of the sweep's
        # last run: the graph stops once it says the sweep's stream ended (or it went silent).
        final = supervisor.final
        if final is not None:
            mark.setdefault("verdict", time.time())
        while run.outcome == "complete" and final is not None and \
                final.state != topics.SWEEP_STALE and final.sweep_id not in supervisor.streamed \
                and time.monotonic() < deadline:
            domain.spin_once()
            if not supervisor.response_alive(STREAM_SILENCE_S):
                # Heartbeats stop with the sweep, whose account was published just before: give
                # it a moment; if it never comes, the bag check says what is missing.
                end = time.monotonic() + STREAM_SILENCE_S
                while time.monotonic() < end and final.sweep_id not in supervisor.streamed:
                    domain.spin_once()
                break
        mark["streamed"] = time.time()
        # The report draws Fig. 3 from the bag: give the viz node's panel solve time to land;
        # the stability boundary needs the latched loads and modal basis (a verdict can come
        # first).
        end = time.monotonic() + SURFACE_WAIT_S
        while run.outcome == "complete" and time.monotonic() < end and \
                not (supervisor.surface and len(supervisor.inputs) == wanted_inputs):
            domain.spin_once()
        mark["inputs"] = time.time()
        # The flight: every telemetry row judged (its status received), within the timeout.
        while run.outcome == "complete" and supervisor.flight_received < flight_rows:
            domain.spin_once()
            dead = nodes.dead()
            if dead:
                run.failure = "; ".join(d.describe() for d in dead)
                run.outcome = "failed"
            elif time.monotonic() > deadline:
                run.failure = (f"the flight margin judged {supervisor.flight_received} of "
                               f"{flight_rows} telemetry rows within --timeout {timeout_s:g} s")
                run.outcome = "failed"
        if study is not None and run.outcome == "complete":
            _publish_study(domain, nodes, parameters, study, deadline, timeout_s, run)
    except KeyboardInterrupt:
        run.outcome = "interrupted"
        run.failure = "interrupted"
    finally:
        mark["stop_begin"] = time.time()
        with StopShield():
            # A refused run's in-process recorder would report closing the bag taken back.
            with contextlib.redirect_stderr(io.StringIO()) if run.foreign else \
                    contextlib.nullcontext():
                run.exits = nodes.stop()
            for stop in on_stop:
                stop()
        mark["stop_end"] = time.time()
        mark.update(getattr(nodes, "stop_times", {}))
    run.wall_s = time.monotonic() - domain.joined
    run.final = supervisor.final or supervisor.latest
    run.inputs = dict(supervisor.inputs)
    if run.outcome == "complete":
        if run.final is not None and run.final.state == topics.SWEEP_STALE:
            run.outcome = "failed"
            run.failure = ("the sweep went STALE: the response stopped before every run was "
                           "judged")
        recorder_code = run.exits.get(RECORDER.name)
        if run.outcome == "complete" and recorder_code not in (0, None):
            run.outcome = "failed"
            run.failure = (f"the recorder exited with code {recorder_code}: the bag may be "
                           "incomplete")
    return run
