"""The ModalBasis API: counts, truncation, normalisation, signs, errors, the sample vehicle."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from launchdiv_ros.core import fe_beam
from launchdiv_ros.core.errors import ConfigError, InputError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.modal import ModalBasis, compare_bases, modal_basis
from launchdiv_ros.core.vehicle import Structure

SAMPLE = Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml"


def tapered(n: int = 12, inertia: float = 1.0) -> Structure:
    x = np.linspace(0.2, 3.5, n)
    mass = np.linspace(4.0, 14.0, n)
    return Structure(x=x, mass=mass, rotary_inertia=inertia * 0.01 * mass,
                     flexural_rigidity=np.linspace(1.5e5, 3.0e5, n - 1))


def test_partial_count_equals_the_prefix_of_all_modes() -> None:
    s = tapered()
    full = modal_basis(s)
    assert full.count == 24 and full.elastic_count == 22 and full.station_count == 12
    for count in (2, 3, 9, 23):
        part = modal_basis(s, count=count)
        assert part.count == count
        np.testing.assert_allclose(part.frequencies, full.frequencies[:count], rtol=1e-12)
        np.testing.assert_allclose(part.deflection, full.deflection[:count], rtol=0,
                                   atol=1e-9 * np.abs(full.deflection).max())
    cut = full.truncated(9)
    np.testing.assert_array_equal(cut.frequencies, full.frequencies[:9])
    np.testing.assert_array_equal(cut.shear, full.shear[:9])
    np.testing.assert_allclose(full.frequencies_hz, full.frequencies / (2 * np.pi))


@pytest.mark.parametrize("bad", [1, 0, 25, -3])
def test_count_out_of_range_is_an_input_error(bad: int) -> None:
    with pytest.raises(InputError, match=r"count = -?\d+: must be between 2"):
        modal_basis(tapered(), count=bad)


@pytest.mark.parametrize("bad", ["9", 9.0, True])
def test_count_must_be_an_integer(bad: object) -> None:
    with pytest.raises(InputError, match="count"):
        modal_basis(tapered(), count=bad)  # type: ignore[arg-type]


def test_unknown_method_and_bad_truncation() -> None:
    basis = modal_basis(tapered(), count=6)
    with pytest.raises(InputError, match="method"):
        modal_basis(tapered(), method="lanczos")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        basis.truncated(7)
    with pytest.raises(InputError):
        basis.truncated(1)


def test_basis_is_immutable() -> None:
    basis = modal_basis(tapered(), count=5)
    with pytest.raises(ValueError):
        basis.deflection[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        basis.frequencies = np.zeros(5)  # type: ignore[misc]
    with pytest.raises(ValueError):
        ModalBasis(stations_x=basis.stations_x, frequencies=basis.frequencies,
                   deflection=basis.deflection[:, :3], slope=basis.slope, moment=basis.moment,
                   shear=basis.shear)


@pytest.mark.parametrize("method", ["tmm", "fe"])
def test_unit_generalised_mass_and_sign_convention(method: str) -> None:
    s = tapered()
    basis = modal_basis(s, method=method)  # type: ignore[arg-type]
    np.testing.assert_allclose(basis.generalised_mass(s), np.eye(basis.count), atol=1e-9)
    assert np.all(basis.deflection[:, 0] > 0.0)
    again = modal_basis(s, method=method)  # type: ignore[arg-type]
    np.testing.assert_array_equal(again.deflection, basis.deflection)


def test_paper_eq_6d_differs_when_rotary_inertia_is_present() -> None:
    with_j = modal_basis(tapered(inertia=1.0), count=6)
    without_j = modal_basis(tapered(inertia=0.0), count=6)
    s_j, s_0 = tapered(inertia=1.0), tapered(inertia=0.0)
    eq_6d_j = np.sum(s_j.mass * with_j.deflection**2, axis=1)
    eq_6d_0 = np.sum(s_0.mass * without_j.deflection**2, axis=1)
    # Eq. 6d's Σ m y² is 1 only without rotary inertia; with J > 0 our Σ m y² < 1 for pitch and
    # elastic modes (the rest is Σ J ψ²).
    np.testing.assert_allclose(eq_6d_0, 1.0, rtol=1e-12)
    assert np.all(eq_6d_j[1:] < 1.0 - 1e-6)
    assert "6d" in with_j.normalisation


def test_json_document_has_the_exact_keys() -> None:
    basis = modal_basis(tapered(), count=4)
    doc = basis.to_json()
    assert set(doc) == {"stations_x_m", "frequencies_rad_s", "modes", "normalisation"}
    assert len(doc["modes"]) == 4  # type: ignore[arg-type]
    for mode in doc["modes"]:  # type: ignore[union-attr]
        assert set(mode) == {"frequency_rad_s", "deflection", "slope"}
    assert doc["frequencies_rad_s"][:2] == [0.0, 0.0]  # type: ignore[index]


def test_compare_bases_detects_a_difference() -> None:
    s = tapered()
    a, b = modal_basis(s), modal_basis(s, method="fe")
    same = compare_bases(a, b)
    assert same.frequency < 1e-8 and same.frequency_ok and same.shape_ok
    wrong = dataclasses.replace(b, frequencies=b.frequencies * (1 + 1e-6))
    assert not compare_bases(a, wrong).frequency_ok
    factor = (1 + 1e-4 * np.arange(b.count))[:, None]
    skewed = dataclasses.replace(b, deflection=b.deflection * factor)
    assert not compare_bases(a, skewed).shape_ok


def test_bad_structures_are_refused_at_construction_not_here() -> None:
    good = tapered()
    with pytest.raises(ConfigError, match="flexural_rigidity"):
        Structure(x=good.x, mass=good.mass, rotary_inertia=good.rotary_inertia,
                  flexural_rigidity=-good.flexural_rigidity)
    with pytest.raises(ConfigError, match="strictly increasing"):
        Structure(x=good.x[::-1], mass=good.mass, rotary_inertia=good.rotary_inertia,
                  flexural_rigidity=good.flexural_rigidity)
    with pytest.raises(ConfigError, match="rotary_inertia"):
        Structure(x=good.x, mass=good.mass, rotary_inertia=-good.rotary_inertia,
                  flexural_rigidity=good.flexural_rigidity)
    with pytest.raises(ConfigError, match="mass"):
        Structure(x=good.x, mass=np.zeros_like(good.mass), rotary_inertia=good.rotary_inertia,
                  flexural_rigidity=good.flexural_rigidity)


def test_sample_vehicle_modes_agree_with_fe() -> None:
    vehicle = load_vehicle(str(SAMPLE))
    s = vehicle.structure
    basis = modal_basis(s, vehicle.analysis.modes)
    assert basis.count == vehicle.analysis.modes == 9
    fe = fe_beam.fe_modes(s)
    np.testing.assert_allclose(basis.frequencies[2:] ** 2, fe.omega_squared[2:9], rtol=1e-8)
    comparison = compare_bases(basis, modal_basis(s, 9, method="fe"))
    assert comparison.frequency < 1e-8 and comparison.shape < 1e-6
    # A plausible sounding rocket: first bending mode between 10 and 100 Hz.
    assert 10.0 < basis.frequencies_hz[2] < 100.0
