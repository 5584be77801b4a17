"""The message contract (launchdiv_ros.interfaces.messages): every conversion round-trips exactly,
the raw
CDR parser of the monitor agrees with rclpy's deserializer, malformed layouts are refused naming
the field, and the decoders read plain duck-typed objects (as mcap-ros2-support gives)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import ros_helpers as rh

from launchdiv_ros.interfaces import messages, rosenv, topics

rosenv.prepare()

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402


def test_loads_and_basis_round_trip_bit_for_bit() -> None:
    loads = rh.synthetic_loads()
    msg = messages.loads_to_message(loads)
    assert [d.label for d in msg.layout.dim] == list(topics.LOADS_DIMS)
    assert [(d.size, d.stride) for d in msg.layout.dim] == [(4, 12), (3, 3)]
    back = messages.loads_from_message(msg, 0.16, 0.02)
    for name in ("stations_x", "cn_alpha", "cm_alpha"):
        assert np.array_equal(getattr(back, name), getattr(loads, name))
    basis = rh.synthetic_basis()
    decoded = messages.basis_from_messages(
        messages.frequencies_to_message(basis.frequencies), messages.modes_to_message(basis)
    )
    for name in ("stations_x", "frequencies", "deflection", "slope"):
        assert np.array_equal(getattr(decoded, name), getattr(basis, name))


def test_a_basis_whose_messages_disagree_is_refused() -> None:
    basis = rh.synthetic_basis()
    freq = messages.frequencies_to_message(basis.frequencies)
    swapped = messages.modes_to_message(basis)
    dims = swapped.layout.dim
    dims[0].label, dims[1].label = dims[1].label, dims[0].label
    with pytest.raises(messages.MalformedMessageError, match="labels"):
        messages.basis_from_messages(freq, swapped)
    with pytest.raises(messages.MalformedMessageError, match="has 3 modes"):
        messages.basis_from_messages(messages.frequencies_to_message([0.0, 1.0]),
                                     messages.modes_to_message(basis))


def test_malformed_loads_are_refused_naming_the_rule() -> None:
    msg = messages.loads_to_message(rh.synthetic_loads())
    msg.data = msg.data[:-1]
    with pytest.raises(messages.MalformedMessageError, match="needs 12"):
        messages.loads_from_message(msg, 0.16, 0.02)
    msg = messages.loads_to_message(rh.synthetic_loads())
    msg.layout.dim[0].stride = 3
    with pytest.raises(messages.MalformedMessageError, match="row-major"):
        messages.loads_from_message(msg, 0.16, 0.02)
    msg = messages.loads_to_message(rh.synthetic_loads())
    msg.data[3] = math.nan
    with pytest.raises(messages.MalformedMessageError, match="finite"):
        messages.loads_from_message(msg, 0.16, 0.02)


def test_run_info_and_status_round_trip_and_read_duck_typed_objects() -> None:
    info = messages.RunInfo("s/run001", 8500.0, 5.0, 0.001, 0.018, 0.015, "s", 1, 3, 8000.0, 10,
                            "held", "rocket", real_time_factor=0.5)
    msg = messages.run_info_to_message(info)
    assert messages.run_info_from_message(msg) == info
    # the same values as plain objects, level as int: what an offline decoder hands over
    duck = SimpleNamespace(
        hardware_id="rocket", level=0,
        values=[SimpleNamespace(key=kv.key, value=kv.value) for kv in msg.values],
    )
    assert messages.run_info_from_message(duck) == info
    verdict = messages.RunVerdict("s/run001", 8500.0, 5.0, 0.015, 0.15, 0.01, 0.08, 0.0873,
                                  -0.0027, topics.STATE_STABLE, 16, 0)
    sweep = messages.SweepVerdict("s", 8865.0, 10.8, True, 8000.0, 5.0, 1, 3, False,
                                  topics.SWEEP_RUNNING, (verdict,))
    back = messages.sweep_from_message(messages.status_to_message(sweep, "rocket"))
    assert back == sweep
    stale = messages.RunVerdict.stale(info, 3, 0)
    assert stale.level == topics.LEVEL_STALE and math.isnan(stale.delta_phi_rad)
    missing = SimpleNamespace(hardware_id="", level=0, values=[])
    with pytest.raises(messages.MalformedMessageError, match="run_id"):
        messages.run_info_from_message(missing)


def test_status_cache_gives_the_same_message_and_rebuilds_a_replaced_verdict() -> None:
    first = messages.RunVerdict("s/run000", 8000.0, 5.0, 0.015, 0.15, 0.01, 0.08, 0.0873,
                                -0.0027, topics.STATE_STABLE, 16, 0)
    second = messages.RunVerdict("s/run001", 9000.0, 5.0, 0.015, 0.15, 0.01, 0.08, 0.0873,
                                 0.0031, topics.STATE_UNSTABLE, 16, 0)

    def sweep(*runs: messages.RunVerdict) -> messages.SweepVerdict:
        return messages.SweepVerdict("s", 8500.0, 6.25, True, 8000.0, 5.0, len(runs), 3,
                                     False, topics.SWEEP_RUNNING, runs)

    def fields(msg: object) -> list[tuple]:
        return [(s.level, s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
                for s in msg.status]

    cache: dict = {}
    for runs in ((first,), (first, second)):
        cached = messages.status_to_message(sweep(*runs), "rocket", None, cache)
        assert fields(cached) == fields(messages.status_to_message(sweep(*runs), "rocket"))
        assert messages.sweep_from_message(cached) == sweep(*runs)
    assert set(cache) == {"s/run000", "s/run001"}
    # A different verdict object under a known run id is converted afresh.
    stale = messages.RunVerdict.stale(messages.RunInfo("s/run001", 9000.0, 5.0, 0.001, 0.018,
                                                       0.015), 3, 0)
    back = messages.sweep_from_message(
        messages.status_to_message(sweep(first, stale), "rocket", None, cache))
    assert back.runs[1].state == topics.STATE_STALE


def test_drain_waits_only_on_a_dense_stream(monkeypatch: pytest.MonkeyPatch) -> None:
    from launchdiv_ros.interfaces import draining

    class Handle:
        def __init__(self, queued: int) -> None:
            self.queued = queued

        def __enter__(self) -> Handle:
            return self

        def __exit__(self, *_: object) -> None:
            return None

        def take_message(self, _type: object, _raw: bool) -> tuple[bytes, None] | None:
            if not self.queued:
                return None
            self.queued -= 1
            return b"x", None

    slept: list[float] = []
    monkeypatch.setattr(draining.time, "sleep", slept.append)
    taken: list[bytes] = []
    for queued in (0, 1, 5):
        subscription = SimpleNamespace(handle=Handle(queued), msg_type=JointState)
        count = draining.drain_subscription(subscription, lambda data, _info: taken.append(data),
                                            100, wait_s=0.002, dense=2)
        assert count == queued
    assert slept == [0.002] and len(taken) == 6  # only after the drain that found 5
    subscription = SimpleNamespace(handle=Handle(0), msg_type=JointState)
    draining.drain_subscription(subscription, lambda data, _info: None, 100)
    assert slept == [0.002, draining.BATCH_WAIT_S]  # the default: always, the recorder's


@pytest.mark.parametrize("names", [topics.station_names(100), ["a", "bbbbbbb", "cc"], []])
def test_raw_state_parser_agrees_with_rclpy(names) -> None:
    n = len(names)
    rng = np.random.default_rng(7)
    y, ydot, alpha = rng.normal(size=(3, n))
    msg = messages.state_to_message("sweep01/run007", 0.0153, y, ydot, alpha, names)
    data = serialize_message(msg)
    full = deserialize_message(data, JointState)
    raw = messages.parse_state_cdr(data)
    assert raw.run_id == full.header.frame_id == "sweep01/run007"
    assert raw.t == messages.state_time(full)
    assert raw.name_count == n
    assert np.array_equal(raw.local_incidence, np.asarray(full.effort))
    assert np.array_equal(raw.local_incidence, alpha)
    with pytest.raises(messages.MalformedMessageError):
        messages.parse_state_cdr(data[: len(data) // 2])
    if n:
        wrong = messages.state_to_message("r", 0.0, y, ydot, alpha[:-1], names)
        with pytest.raises(messages.MalformedMessageError, match="one per station"):
            messages.raw_state_incidence(messages.parse_state_cdr(serialize_message(wrong)))


def test_stamps_round_to_the_nanosecond() -> None:
    for t in (0.0, 0.015, 0.018, 1.0 - 1e-10, 12.3456789):
        sec, nanosec = messages.time_to_stamp(t)
        assert 0 <= nanosec < 1_000_000_000
        assert abs(sec + nanosec * 1e-9 - t) <= 0.5e-9 + 1e-15 * t


@pytest.mark.parametrize("names", [topics.station_names(100), ["a", "bbb", "cc"], ["x"]])
def test_state_encoder_writes_the_message_state_to_message_builds(names) -> None:
    # Byte equality is not the test: rclpy leaves alignment padding uninitialised.
    rng = np.random.default_rng(3)
    encoder = messages.StateEncoder("sweep02/run001", names)
    for t in (0.0, 0.0153, 7.25):
        y, ydot, alpha = rng.normal(size=(3, len(names)))
        data = encoder.encode(t, y, ydot, alpha)
        expected = messages.state_to_message("sweep02/run001", t, y, ydot, alpha, names)
        assert deserialize_message(data, JointState) == expected
        raw = messages.parse_state_cdr(data)
        assert raw.t == messages.state_time(expected)
        assert np.array_equal(raw.local_incidence, alpha)


def test_state_parser_remembers_the_layout_and_still_catches_every_change() -> None:
    # Each message through one StateParser must read exactly as parse_state_cdr reads it alone.
    rng = np.random.default_rng(11)
    names = topics.station_names(100)

    def state(run_id, t, n_pos, n_eff, station_names):
        y, ydot = rng.normal(size=n_pos), rng.normal(size=n_pos)
        msg = messages.state_to_message(run_id, t, y, ydot, rng.normal(size=n_eff), station_names)
        return serialize_message(msg)

    encoder = messages.StateEncoder("sweep01/run000", names)
    stream = [encoder.encode(k * 1e-4, *rng.normal(size=(3, 100))) for k in range(5)]
    stream += [
        state("sweep01/run001", 0.0, 100, 100, names),  # a new run id, same size
        state("sweep01/run001", 1e-4, 100, 100, names),
        state("sweep01/run001", 2e-4, 100, 100, [n.replace("0", "x") for n in names]),
        state("sweep01/run001", 3e-4, 101, 99, names),  # same size, arrays resized: malformed
        state("sweep01/run001", 4e-4, 100, 100, names),
        state("s", 5e-4, 3, 3, ["a", "b", "c"]),
    ]
    parser = messages.StateParser()
    for data in stream:
        want = messages.parse_state_cdr(data)
        got = parser.parse(data)
        assert (got.run_id, got.t, got.name_count) == (want.run_id, want.t, want.name_count)
        assert np.array_equal(got.local_incidence, want.local_incidence)
        assert np.array_equal(got.local_incidence, deserialize_message(data, JointState).effort)
    assert parser.reused >= 4  # the encoder's run, at least, took the remembered layout
    resized = parser.parse(stream[8])
    with pytest.raises(messages.MalformedMessageError, match="one per station"):
        messages.raw_state_incidence(resized)
    with pytest.raises(messages.MalformedMessageError):
        parser.parse(stream[-2][: len(stream[-2]) - 8])  # truncated: not mistaken for the layout
