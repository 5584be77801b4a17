"""Barrowman's estimate (launchdiv_ros.core.aero.barrowman) against docs/conventions.md §6
and RocketPy."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from launchdiv_ros.core.aero.barrowman import fin_set, total, vehicle_estimate
from launchdiv_ros.core.errors import InputError, UnsupportedError
from launchdiv_ros.core.geometry import nose_volume
from launchdiv_ros.core.io import load_vehicle

SAMPLE = str(Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml")


def test_worked_example_of_the_conventions():
    """d = 0.1, a = 0.2, b = 0.1, s = 0.1, X_R = 0.1, N = 4: 9.4932 per rad (7.1199 without K)."""
    estimate = fin_set(4, 0.2, 0.1, 0.1, 0.1, 0.0, 0.1, 0.05)
    assert estimate.cn_alpha == pytest.approx(9.4932, abs=5e-5)
    assert estimate.cn_alpha_fins == pytest.approx(7.1199, abs=5e-5)
    assert estimate.interference == pytest.approx(1.0 + 0.05 / 0.15)


def test_centre_of_pressure_limits():
    """A rectangular unswept fin loads at its quarter chord; a delta (b = 0) at the classical
    X_R(1/3) + a/6 (from the formula's limits, independently of the general expression)."""
    rect = fin_set(4, 0.3, 0.3, 0.1, 0.0, 2.0, 0.1, 0.05)
    assert rect.x_cp == pytest.approx(2.0 + 0.3 / 4.0, rel=1e-12)
    delta = fin_set(4, 0.3, 0.0, 0.1, 0.3, 2.0, 0.1, 0.05)
    assert delta.x_cp == pytest.approx(2.0 + 0.1 + 0.05, rel=1e-12)


def test_compressible_form_reduces_to_the_incompressible_one():
    low = fin_set(4, 0.24, 0.12, 0.16, 0.12, 3.42, 0.16, 0.08, mach=1e-8)
    zero = fin_set(4, 0.24, 0.12, 0.16, 0.12, 3.42, 0.16, 0.08)
    high = fin_set(4, 0.24, 0.12, 0.16, 0.12, 3.42, 0.16, 0.08, mach=0.8)
    assert low.cn_alpha == pytest.approx(zero.cn_alpha, rel=1e-12)
    assert zero.cn_alpha < high.cn_alpha < zero.cn_alpha / math.sqrt(1 - 0.64)
    # Four fins in "+" or "×" carry N/2 = 2 single-fin slopes; three carry 3/2.
    three = fin_set(3, 0.24, 0.12, 0.16, 0.12, 3.42, 0.16, 0.08)
    assert three.cn_alpha == pytest.approx(0.75 * zero.cn_alpha, rel=1e-12)


def test_sample_vehicle_matches_rocketpy():
    """RocketPy 1.13.0 (run once, docs/validation.md) gave C_Nα 10.967909 /rad and
    x_cp 2.932312 m at M = 0 and 11.918582 /rad at M = 0.8 for the sample vehicle."""
    vehicle = load_vehicle(SAMPLE)
    parts = vehicle_estimate(vehicle, mach=0.0)
    nose = parts[0]
    assert nose.cn_alpha == pytest.approx(2.0, rel=1e-12)
    s_base = math.pi * 0.08**2
    assert nose.x_cp == pytest.approx(0.64 - nose_volume("tangent_ogive", 0.64, 0.08) / s_base)
    assert nose.x_cp == pytest.approx(0.466 * 0.64, rel=0.01)  # docs/conventions.md: ≈ 0.466 L
    both = total(parts)
    assert both.cn_alpha == pytest.approx(10.967909, rel=1e-6)
    assert both.x_cp == pytest.approx(2.932312, rel=1e-6)
    assert total(vehicle_estimate(vehicle, mach=0.8)).cn_alpha == pytest.approx(11.918582,
                                                                                rel=1e-6)


def test_cone_nose_centre_of_pressure_is_two_thirds():
    from launchdiv_ros.core.vehicle import Geometry, Nose, Section

    vehicle = load_vehicle(SAMPLE)
    cone = Geometry(nose=Nose("cone", 0.5, 0.16), sections=(Section(3.18, 0.16),), base="flat")
    parts = vehicle_estimate(type(vehicle)(vehicle.name, vehicle.reference, cone,
                                           vehicle.structure, vehicle.flight))
    assert parts[0].x_cp == pytest.approx(2.0 * 0.5 / 3.0, rel=1e-6)


def test_bad_fins_raise():
    with pytest.raises(InputError, match="fins"):
        fin_set(4, -0.2, 0.1, 0.1, 0.1, 0.0, 0.1, 0.05)
    with pytest.raises(UnsupportedError, match="mach"):
        fin_set(4, 0.2, 0.1, 0.1, 0.1, 0.0, 0.1, 0.05, mach=1.5)
