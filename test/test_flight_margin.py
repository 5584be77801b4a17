"""The live margin's lookup (core.flight_margin), bag-free: the envelope table of the sample's
flight looked up at telemetered conditions equals the offline envelope at the same conditions.

A coarse mesh and a dozen requested flight times keep the envelope to a few seconds.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from launchdiv_ros.core import flight_margin as fm
from launchdiv_ros.core.envelope import flight_envelope
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.flight.trajectory import read_trajectory
from launchdiv_ros.core.io import load_vehicle

ROOT = Path(__file__).resolve().parents[1]
# around max q and the minimum margin, both sides of the transonic band, the coast
TIMES = (0.5, 1.2, 1.8, 2.0, 3.0, 4.0, 4.26, 4.5, 8.0, 22.0, 23.4, 40.0)


@pytest.fixture(scope="module")
def envelope():
    vehicle = load_vehicle(str(ROOT / "config" / "sample_vehicle.yaml"))
    trajectory = read_trajectory(str(ROOT / "config" / "sample_trajectory.csv"))
    return flight_envelope(vehicle, trajectory, times=TIMES, resolution="coarse", refine=0)


@pytest.fixture(scope="module")
def table(envelope):
    return fm.envelope_table(envelope)


def test_margin_at_every_envelope_point_equals_the_offline_envelope(envelope, table) -> None:
    computed = 0
    for point in envelope.points:
        live = fm.live_margin(table, point.time_s, point.mach, point.dynamic_pressure_pa)
        if point.transonic:
            assert live.state == fm.STATE_TRANSONIC and live.margin is None
            continue
        computed += 1
        assert live.state == fm.STATE_MARGIN
        assert live.lambda_N == pytest.approx(point.lambda_N, rel=1e-12)
        assert live.margin == pytest.approx(point.margin_boundary, rel=1e-12)
        assert live.margin_criterion == pytest.approx(point.margin_criterion, rel=1e-12)
        # the same as Envelope.lambda_div_at at that condition (its cache or a fresh solve)
        again = envelope.lambda_div_at(point.time_s)
        assert live.margin == pytest.approx(again.margin_boundary, rel=1e-12)
    assert computed >= 9


def test_between_points_the_lookup_interpolates_the_envelope_in_time(envelope, table) -> None:
    # Midway between computed neighbours λ_div is linear in t; Envelope.lambda_div_at solves
    # the true condition there. Linear interpolation over the plan's curve stays within a few
    # per cent of it on the sample (λ_div varies smoothly between points).
    for t0, t1 in ((3.0, 4.0), (4.0, 4.26), (4.5, 8.0)):
        t = 0.5 * (t0 + t1)
        condition = envelope.condition(t)
        live = fm.live_margin(table, t, condition.mach, condition.dynamic_pressure_pa)
        exact = envelope.lambda_div_at(t)
        assert live.state == fm.STATE_MARGIN
        assert live.lambda_div_N == pytest.approx(exact.result.lambda_boundary_N, rel=0.05)
        low, high = sorted(envelope.lambda_div_at(s).result.lambda_boundary_N for s in (t0, t1))
        assert low <= live.lambda_div_N <= high


def test_live_q_sets_lambda_and_the_plan_sets_lambda_div(table) -> None:
    t = 4.26
    a = fm.live_margin(table, t, 2.7, 4.0e5)
    b = fm.live_margin(table, t, 2.7, 8.0e5)
    assert a.lambda_div_N == b.lambda_div_N
    assert b.lambda_N == pytest.approx(2.0 * a.lambda_N)
    assert b.margin + 1.0 == pytest.approx((a.margin + 1.0) / 2.0, rel=1e-12)
    assert a.below(a.margin + 1e-9) and not a.below(a.margin)


def test_no_margin_where_none_is_known(table) -> None:
    transonic = fm.live_margin(table, 1.9, 1.05, 1.0e5)  # between 1.8 (transonic) and 2.0
    assert transonic.state == fm.STATE_TRANSONIC and transonic.margin is None
    assert "transonic" in transonic.reason
    # the telemetry's Mach number in the band, whatever the plan says there
    off_plan = fm.live_margin(table, 3.0, 1.0, 1.0e5)
    assert off_plan.state == fm.STATE_TRANSONIC and off_plan.margin is None
    outside = fm.live_margin(table, 0.1, 0.05, 10.0)
    assert outside.state == fm.STATE_OUTSIDE and outside.margin is None
    unloaded = fm.live_margin(table, 40.0, 0.5, 0.0)
    assert unloaded.state == fm.STATE_UNLOADED and unloaded.margin is None


@pytest.mark.parametrize(("t", "m", "q", "field"), [
    (math.nan, 2.0, 1e5, "flight_time_s"), (3.0, math.nan, 1e5, "mach"),
    (3.0, 2.0, -1.0, "dynamic_pressure_pa"), (3.0, -0.1, 1e5, "mach"),
    (3.0, 2.0, math.inf, "dynamic_pressure_pa")])
def test_bad_telemetry_is_refused_naming_the_field(table, t, m, q, field) -> None:
    with pytest.raises(InputError, match=field):
        fm.live_margin(table, t, m, q)


def test_table_round_trips_through_its_finite_array(table) -> None:
    array = table.to_array()
    assert np.all(np.isfinite(array)) and array.shape == (table.size, len(fm.TABLE_FIELDS))
    back = fm.EnvelopeTable.from_array(array)
    for name in ("time_s", "mach", "lambda_boundary_N", "lambda_criterion_N", "transonic"):
        np.testing.assert_array_equal(getattr(back, name), getattr(table, name))
    assert back.reference_area_m2 == table.reference_area_m2
    broken = array.copy()
    broken[3, 0] = broken[2, 0]
    with pytest.raises(InputError, match="row 3, time_s"):
        fm.EnvelopeTable.from_array(broken)
    broken = array.copy()
    broken[1, 5] = -2.0
    with pytest.raises(InputError, match="row 1, lambda_boundary_N"):
        fm.EnvelopeTable.from_array(broken)
