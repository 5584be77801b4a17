"""Request/reply sweeps over ROS with standard interfaces, and a graph a test owns.

The protocol (docs/interfaces.md, "A sweep by request"): set the response node's
parameters with its standard ``set_parameters`` service (rcl_interfaces/srv/SetParameters:
``lambda_values`` N, ``alpha_deg`` deg), call its ``start`` service (std_srvs/Trigger), which
answers with the sweep id or says why it refuses, then read the monitor's verdict on the latched
status topic, the entry named ``launchdiv/divergence/sweep/<sweep id>``; the sweep's stream is
over when the response's progress topic says ``sweep_done`` for that id. :class:`GraphClient` is
that protocol (its service calls: launchdiv_ros.runtime.sweep_requests), verifying what it reads
with the graph key; :class:`LaunchdivGraph` starts a graph (each node its own
process, the recorder writing a bag), hands out a client and stops it all.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.interfaces import auth, messages, rosenv, topics
from launchdiv_ros.runtime.sweep_requests import (
    CALL_TIMEOUT_S,
    READY_TIMEOUT_S,
    ResponseNodeRequests,
    SweepRefusedError,
    sweep_values,
)

__all__ = ["GraphClient", "LaunchdivGraph", "SweepRefusedError"]


class GraphClient:
    """The request/reply protocol on a graph in ROS domain ``domain_id`` and ``namespace``,
    trusting what ``graph_key`` signs, following the sweeps whose id holds ``sweep_tag``.

    The service calls are launchdiv_ros.runtime.sweep_requests (the rule the Foxglove bridge's
    ground station follows too), spun on this client's own executor while they wait."""

    def __init__(self, domain_id: int, *, graph_key: bytes, sweep_tag: str,
                 namespace: str = "") -> None:
        rosenv.prepare()
        from launchdiv_ros.runtime.supervisor import Domain

        self.domain = Domain(domain_id, sweep_tag, graph_key, topics.check_namespace(namespace))
        self.requests = ResponseNodeRequests(self.domain.supervisor.node,
                                             spin=self.domain.spin_once,
                                             timeout_s=CALL_TIMEOUT_S)

    def set_parameters(self, **values: Any) -> None:
        """Set response-node parameters (name=value; floats, lists of floats, strings, bools);
        SweepRefusedError with the node's reason when one is refused."""
        for result in self.requests.set_parameters(values):
            if not result.accepted:
                raise SweepRefusedError(result.describe())

    def start(self, ready_timeout_s: float = READY_TIMEOUT_S) -> str:
        """Call ``start``; the sweep id. A refusal that only waits for the graph (its inputs,
        its readers) is tried again until ``ready_timeout_s``; any other is SweepRefusedError."""
        return self.requests.start_when_ready(ready_timeout_s)

    def wait(self, sweep_id: str, timeout_s: float) -> messages.SweepVerdict:
        """The final status of ``sweep_id`` once its stream has ended (every sample sent, so the
        recorder has it); SweepRefusedError on a timeout, with the last status seen."""
        supervisor = self.domain.supervisor
        deadline = time.monotonic() + timeout_s
        while True:
            status = supervisor.statuses.get(sweep_id)
            final = status is not None and (status.complete or
                                            status.state == topics.SWEEP_STALE)
            if final and (sweep_id in supervisor.streamed or
                          status.state == topics.SWEEP_STALE):
                return status
            if time.monotonic() > deadline:
                seen = "no status" if status is None else (
                    f"{status.runs_done}/{status.run_count} runs judged, {status.state}")
                raise SweepRefusedError(f"{sweep_id}: no final verdict within {timeout_s:g} s "
                                   f"({seen})")
            self.domain.spin_once(0.05)

    def sweep(self, lambdas: Sequence[float], alpha_deg: float, *,
              timeout_s: float = 120.0) -> messages.SweepVerdict:
        """One λ sweep (λ in N, α0 in deg) by request/reply: the monitor's final verdict (runs
        with their Δφ and state, λ_div N, margin %)."""
        self.set_parameters(**sweep_values(lambdas, alpha_deg))
        return self.wait(self.start(), timeout_s)

    def close(self) -> None:
        self.domain.close()


class LaunchdivGraph:
    """A launchdiv graph a test owns: every node its own process in ``domain_id`` (localhost
    discovery) and ``namespace``, the recorder writing ``out_dir``, the panel meshes at
    ``resolution``, on simulated time with ``sim_time``; sweeps by request (:meth:`sweep`);
    :meth:`stop` finishes the bag and returns its directory."""

    def __init__(self, config: str | Path, out_dir: str | Path, *, domain_id: int,
                 namespace: str = "", resolution: str | None = "coarse",
                 sim_time: bool = False, env: dict[str, str] | None = None) -> None:
        import os

        from launchdiv_ros.runtime import graph

        rosenv.prepare()
        self.namespace = topics.check_namespace(namespace)
        self.out_dir = Path(out_dir)
        if self.out_dir.exists():
            raise InputError(f"out_dir = '{self.out_dir}': must not exist (the recorder makes it)")
        self.domain_id = int(domain_id)
        key, tag = auth.new_key(), uuid.uuid4().hex
        self.parameters = graph.graph_parameters(
            str(Path(config).resolve()), str(self.out_dir.resolve()), resolution=resolution,
            sweep_tag=tag, autostart=False, alpha_study=False, sim_time=sim_time)
        child_env = dict(os.environ if env is None else env)
        child_env.update(ROS_DOMAIN_ID=str(self.domain_id),
                         ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
        child_env.pop("ROS_LOCALHOST_ONLY", None)
        self.client = GraphClient(self.domain_id, graph_key=key, sweep_tag=tag,
                                  namespace=self.namespace)
        self._nodes = graph.ProcessGraph(self.parameters, child_env,
                                         log_dir=self.out_dir.parent / f"{self.out_dir.name}_logs",
                                         graph_key=key, namespace=self.namespace)
        self._nodes.start()
        self.exit_codes: dict[str, int] | None = None

    def sweep(self, lambdas: Sequence[float], alpha_deg: float, *,
              timeout_s: float = 120.0) -> messages.SweepVerdict:
        """Run one λ sweep (N, deg) and return the monitor's final verdict; a node that died is
        named in the SweepRefusedError raised."""
        dead = self._nodes.dead()
        if dead:
            raise SweepRefusedError("; ".join(d.describe() for d in dead))
        return self.client.sweep(lambdas, alpha_deg, timeout_s=timeout_s)

    @property
    def bag(self) -> Path:
        """The bag directory (complete once :meth:`stop` returned)."""
        return self.out_dir

    def stop(self) -> Path:
        """Stop the graph (the recorder last, so the bag is finished); the bag directory."""
        if self.exit_codes is None:
            try:
                self.exit_codes = self._nodes.stop()
            finally:
                self.client.close()
        return self.out_dir

    def __enter__(self) -> LaunchdivGraph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
