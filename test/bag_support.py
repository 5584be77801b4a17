"""Helpers of the test_bag_* tests: isolated DDS domains, subprocess nodes, synthetic runs.

Every ROS test gets its own DDS domain (dds.fresh_domain) with discovery limited to localhost,
set in this process's rclpy context and in the environment of every subprocess it starts.
"""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from dds import fresh_domain, isolated_env

from launchdiv_ros.bag import BagWriter, QosProfile
from launchdiv_ros.core.divergence import (
    SweepRun,
    interpolate_lambda_div,
    margin_percent,
    slope_criterion,
)
from launchdiv_ros.interfaces import messages, topics


def unique_domain() -> int:
    """A DDS domain id of its own (dds.fresh_domain)."""
    return fresh_domain()


def domain_env(domain: int) -> dict[str, str]:
    """Environment for a subprocess on ``domain`` (localhost discovery only)."""
    return isolated_env(domain)


def wait_for(predicate: Callable[[], bool], timeout: float, step: float = 0.02) -> bool:
    """Poll ``predicate`` until true or ``timeout`` s passed; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


@dataclass
class RosSession:
    """An rclpy context on a private domain, one node and an executor spun in a thread."""

    domain: int
    env: dict[str, str]
    context: Any
    node: Any
    executor: Any
    errors: list[BaseException] = field(default_factory=list)
    _thread: threading.Thread | None = None
    _stop: threading.Event = field(default_factory=threading.Event)

    def spin_in_background(self) -> None:
        """Spin the executor in a thread until the session ends; callback errors are kept."""

        def spin() -> None:
            while not self._stop.is_set() and self.context.ok():
                try:
                    self.executor.spin_once(timeout_sec=0.02)
                except Exception as err:  # kept for the test to report
                    self.errors.append(err)
                    return

        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()

    def stop_spinning(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


@contextmanager
def ros_session(name: str = "bag_test") -> Iterator[RosSession]:
    """An isolated rclpy context (own DDS domain) with one node, torn down at exit."""
    domain = unique_domain()
    env = domain_env(domain)
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    session = RosSession(domain, env, context, node, executor)
    try:
        yield session
    finally:
        session.stop_spinning()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@dataclass
class Process:
    """A subprocess whose stderr lines are collected in the background."""

    popen: subprocess.Popen[str]
    lines: list[str] = field(default_factory=list)

    def saw(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    def output(self) -> str:
        return "".join(self.lines)


def start(command: Sequence[str], env: dict[str, str], cwd: str | None = None) -> Process:
    """Start ``command`` with stderr merged into stdout, collected line by line."""
    popen = subprocess.Popen(
        list(command),
        env=env,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    process = Process(popen)

    def pump() -> None:
        assert popen.stdout is not None
        for line in popen.stdout:
            process.lines.append(line)

    threading.Thread(target=pump, daemon=True).start()
    return process


def recorder_command(out_dir: Path, *params: str) -> list[str]:
    """The recorder node as a subprocess writing to ``out_dir``."""
    command = [sys.executable, "-m", "launchdiv_ros.nodes.recorder_node", "--ros-args",
               "-p", f"out_dir:={out_dir}"]
    for param in params:
        command += ["-p", param]
    return command


def launchdiv_command(*args: str) -> list[str]:
    """The launchdiv CLI as a subprocess."""
    return [sys.executable, "-m", "launchdiv_ros.cli", *args]


# --- a synthetic sweep built with the core functions --------------------------------------------


@dataclass(frozen=True)
class SyntheticSweep:
    """A sweep whose local incidence is linear in time: α_j(t) = α0 + s_j·k·(λ − λ0)·t.

    The nose and tail slopes s_nose, s_tail average to 1, so Δφ(λ) = k·(λ − λ0)·t_c exactly
    (linear interpolation is exact on a linear history) and λ_div = λ0 exactly.
    """

    lambdas: tuple[float, ...] = (7000.0, 8000.0, 9000.0, 10000.0)
    lambda0: float = 8600.0
    k: float = 3.0e-4  # rad/(N·s)
    alpha_deg: float = 5.0
    time_step_s: float = 0.001
    end_time_s: float = 0.018
    compare_time_s: float = 0.0155  # between samples: exercises the interpolation
    stations: int = 5
    reference_lambda: float = 8000.0
    sweep_id: str = "sweep-test"

    def slopes(self) -> np.ndarray:
        # nose 0.5, tail 1.5: they average to 1
        return np.linspace(0.5, 1.5, self.stations)

    def history(self, lam: float) -> tuple[np.ndarray, np.ndarray]:
        t = np.array([i * self.time_step_s
                      for i in range(round(self.end_time_s / self.time_step_s) + 1)])
        alpha0 = math.radians(self.alpha_deg)
        alpha = alpha0 + np.outer(t, self.slopes()) * self.k * (lam - self.lambda0)
        return t, alpha

    def expected_delta_phi(self, lam: float) -> float:
        return self.k * (lam - self.lambda0) * self.compare_time_s


def write_synthetic_sweep(
    out_dir: Path,
    sweep: SyntheticSweep,
    *,
    tamper: Callable[[messages.SweepVerdict], messages.SweepVerdict] | None = None,
    drop_after_s: dict[str, float] | None = None,
    start_stamps_ns: Sequence[int] | None = None,
    legacy_run_info: bool = False,
) -> Path:
    """Record the sweep as the graph would: RUN_INFO, STATE per step, STATUS after each run.

    The verdicts are the core's (slope_criterion on the history, interpolate_lambda_div);
    ``tamper`` may rewrite the final SweepVerdict before it is written; ``drop_after_s`` cuts a
    run's samples after a time (s) and marks it stale, as a monitor that timed out would.
    ``start_stamps_ns``: each run's start stamp (its samples stamped start + t), as the response
    node stamps them; None: stamps from 0 with no start in the run info, as older versions
    wrote. ``legacy_run_info``: the run infos without the keys added since (start stamp, Mach,
    flight speed, compare-time rule).
    """
    from rclpy.serialization import serialize_message

    writer = BagWriter(out_dir, flush_period_s=0.2)
    latched = QosProfile(depth=1, durability="transient_local")
    writer.add_topic(topics.LOADS, topics.FLOAT64_MULTI_ARRAY, [latched])
    for topic in (topics.RUN_INFO, topics.STATE, topics.STATUS):
        spec = topics.TOPIC_QOS[topic]
        writer.add_topic(topic, topics.TOPIC_TYPES[topic],
                         [QosProfile(depth=spec.depth, durability=spec.durability)])
    from std_msgs.msg import Float64MultiArray

    clock = [1_700_000_000 * 10**9]

    def put(topic: str, msg: Any) -> None:
        clock[0] += 1_000_000  # 1 ms apart
        writer.write(topic, serialize_message(msg), clock[0])

    put(topics.LOADS, Float64MultiArray(data=[1.0, 2.0, 3.0]))
    names = topics.station_names(sweep.stations)
    verdicts: list[messages.RunVerdict] = []
    runs: list[SweepRun] = []
    for index, lam in enumerate(sweep.lambdas):
        info = messages.RunInfo(
            run_id=f"run-{index:02d}", lambda_N=lam, alpha_deg=sweep.alpha_deg,
            time_step_s=sweep.time_step_s, end_time_s=sweep.end_time_s,
            compare_time_s=sweep.compare_time_s, sweep_id=sweep.sweep_id, run_index=index,
            run_count=len(sweep.lambdas), reference_lambda_N=sweep.reference_lambda,
            station_count=sweep.stations,
            start_stamp_ns=0 if start_stamps_ns is None else int(start_stamps_ns[index]),
        )
        info_msg = messages.run_info_to_message(info)
        if legacy_run_info:
            added = {"start_stamp_ns", "mach", "flight_speed_m_s", "compare_time_rule"}
            info_msg.values = [kv for kv in info_msg.values if kv.key not in added]
        put(topics.RUN_INFO, info_msg)
        t, alpha = sweep.history(lam)
        cut = (drop_after_s or {}).get(info.run_id)
        zeros = np.zeros(sweep.stations)
        sent = 0
        for ti, row in zip(t, alpha, strict=True):
            if cut is not None and ti > cut:
                break
            put(topics.STATE, messages.state_to_message(info.run_id, ti, zeros, zeros, row, names,
                                                        start_ns=info.start_stamp_ns))
            sent += 1
        if cut is not None:
            verdicts.append(messages.RunVerdict.stale(info, sent, 0))
        else:
            # the monitor's times: t = i·Δt (the stamp, mapped back to the step grid)
            criterion = slope_criterion(t, alpha, info.alpha0_rad, info.compare_time_s)
            # a monitor gives the verdict at the first sample at or after t_compare
            seen = int(np.searchsorted(t, info.compare_time_s, side="left")) + 1
            verdicts.append(messages.RunVerdict.from_criterion(info, criterion, seen, 0))
            runs.append(SweepRun(lam, criterion))
        lambda_div = interpolate_lambda_div(runs)
        done = index + 1 == len(sweep.lambdas)
        verdict = messages.SweepVerdict(
            sweep_id=sweep.sweep_id,
            lambda_div_N=lambda_div if lambda_div is not None else math.nan,
            margin_percent=(margin_percent(lambda_div, sweep.reference_lambda)
                            if lambda_div is not None else math.nan),
            bracketed=lambda_div is not None, reference_lambda_N=sweep.reference_lambda,
            alpha_deg=sweep.alpha_deg, runs_done=index + 1, run_count=len(sweep.lambdas),
            complete=done, state=topics.SWEEP_COMPLETE if done else topics.SWEEP_RUNNING,
            runs=tuple(verdicts),
        )
        if done and tamper is not None:
            verdict = tamper(verdict)
        put(topics.STATUS, messages.status_to_message(verdict))
    writer.close()
    return out_dir
