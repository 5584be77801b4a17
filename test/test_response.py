"""Gust response by modal superposition (physics.md §4), on analytic bases built in the test."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
from aeroelastic_cases import beam_basis, loads, rigid_basis, slender_vehicle

from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.response import (
    GustStepper,
    modal_energy,
    modal_operators,
    simulate_gust,
)

ALPHA0 = math.radians(5.0)


@pytest.fixture(scope="module")
def vehicle():
    basis, station_loads, _ = slender_vehicle()
    return basis, station_loads


def test_gust_starts_at_rest_with_incidence_alpha0(vehicle):
    basis, station_loads = vehicle
    stepper = GustStepper(basis, station_loads, 2.0e5, ALPHA0, 1e-3)
    t, y, ydot, psi, alpha = stepper.current()
    assert t == 0.0
    np.testing.assert_array_equal(y, 0.0)
    np.testing.assert_array_equal(ydot, 0.0)
    np.testing.assert_array_equal(psi, 0.0)
    np.testing.assert_array_equal(alpha, ALPHA0)
    response = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.018)
    assert response.time.shape == (19,)
    assert response.deflection.shape == (19, 10)
    np.testing.assert_array_equal(response.local_incidence[0], ALPHA0)
    np.testing.assert_allclose(response.time[-1], 0.018, rtol=0, atol=1e-15)


def test_held_stepping_is_the_papers_mode_by_mode_recurrence(vehicle):
    """physics.md §4 written out station by station and mode by mode, independently of the
    stepper's affine-map form: loads from the local incidences, held over the step, each mode
    advanced by its closed form (elastic and rigid)."""
    basis, station_loads = vehicle
    lam, dt, steps = 2.0e5, 1e-3, 18
    omega = np.asarray(basis.frequencies)
    y_shape, psi_shape = np.asarray(basis.deflection), np.asarray(basis.slope)
    q, qdot = np.zeros(omega.size), np.zeros(omega.size)
    expected = [np.full(y_shape.shape[1], ALPHA0)]
    for _ in range(steps):
        alpha = ALPHA0 - psi_shape.T @ q
        force = lam * station_loads.cn_alpha * alpha
        moment = lam * station_loads.reference_length * station_loads.cm_alpha * alpha
        load = np.array([np.sum(force * y_shape[k] - moment * psi_shape[k])
                         for k in range(omega.size)])
        for k, w in enumerate(omega):
            if w == 0.0:
                q[k], qdot[k] = (q[k] + qdot[k] * dt + load[k] * dt**2 / 2,
                                 qdot[k] + load[k] * dt)
            else:
                d = load[k] / w**2
                q[k], qdot[k] = ((q[k] - d) * math.cos(w * dt) + qdot[k] / w * math.sin(w * dt)
                                 + d,
                                 -w * (q[k] - d) * math.sin(w * dt) + qdot[k] * math.cos(w * dt))
        expected.append(ALPHA0 - psi_shape.T @ q)
    response = simulate_gust(basis, station_loads, lam, ALPHA0, dt, steps * dt)
    scale = np.max(np.abs(np.array(expected) - ALPHA0))
    assert scale > 1e-3  # the loads really moved the vehicle
    np.testing.assert_allclose(response.local_incidence, np.array(expected), rtol=0,
                               atol=1e-11 * max(1.0, scale))


def test_batch_history_equals_the_stepper_sample_by_sample(vehicle):
    basis, station_loads = vehicle
    response = simulate_gust(basis, station_loads, 1.5e5, ALPHA0, 1e-3, 0.018)
    stepper = GustStepper(basis, station_loads, 1.5e5, ALPHA0, 1e-3)
    for i in range(1, response.time.size):
        t, y, ydot, psi, alpha = stepper.step()
        assert t == response.time[i]
        np.testing.assert_allclose(y, response.deflection[i], rtol=1e-13, atol=1e-18)
        np.testing.assert_allclose(ydot, response.velocity[i], rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(psi, response.slope[i], rtol=1e-13, atol=1e-18)
        np.testing.assert_allclose(alpha, response.local_incidence[i], rtol=1e-13, atol=1e-18)


def _reference_solution(basis, station_loads, lam, alpha0, times):
    """q̈ + (Ω² + λA) q = λ b α0 integrated by an adaptive Runge-Kutta (independent of expm)."""
    ops = modal_operators(basis, station_loads)
    stiffness = np.diag(ops.frequencies**2) + lam * ops.stiffness
    force = lam * ops.gust * alpha0
    k = ops.frequencies.size

    def rhs(_t, state):
        return np.concatenate((state[k:], force - stiffness @ state[:k]))

    solution = scipy.integrate.solve_ivp(
        rhs, (0.0, times[-1]), np.zeros(2 * k), t_eval=times, rtol=1e-12, atol=1e-15,
        method="DOP853",
    )
    return solution.y[:k].T


def test_exact_method_matches_an_independent_ode_solution(vehicle):
    basis, station_loads = vehicle
    response = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.018, method="exact")
    q_ref = _reference_solution(basis, station_loads, 2.0e5, ALPHA0, response.time)
    scale = np.max(np.abs(q_ref))
    assert np.max(np.abs(response.modal_q - q_ref)) < 1e-8 * scale


def test_exact_method_does_not_depend_on_the_step(vehicle):
    basis, station_loads = vehicle
    coarse = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.016, method="exact")
    fine = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1.25e-4, 0.016, method="exact")
    np.testing.assert_allclose(
        fine.local_incidence[::8], coarse.local_incidence, rtol=0, atol=1e-14
    )


def test_held_loads_converge_at_first_order_in_the_step(vehicle):
    """Loads held from the step start: local error O(Δt²) in q̇, global error O(Δt)."""
    basis, station_loads = vehicle
    exact = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.016, method="exact")
    errors = []
    steps = (1e-3, 5e-4, 2.5e-4, 1.25e-4)
    for dt in steps:
        held = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, dt, 0.016, method="held")
        stride = round(1e-3 / dt)
        errors.append(np.max(np.abs(held.local_incidence[::stride] - exact.local_incidence)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # Measured: 0.99 .. 1.00 for this vehicle; the error at Δt = 1 ms is 3.8e-4 rad.
    np.testing.assert_allclose(orders, 1.0, atol=0.05)
    assert errors[0] < 0.02 * ALPHA0


def test_free_vibration_conserves_modal_energy_and_follows_the_closed_form():
    x = np.linspace(0.2, 3.8, 6)
    mass = np.array([5.0, 8.0, 8.0, 8.0, 8.0, 12.0])
    basis = beam_basis(x, mass, mass * 0.05, np.full(5, 3.0e5))
    station_loads = loads(x, np.linspace(1.0, 3.0, 6))
    rng = np.random.default_rng(7)
    q0 = rng.normal(size=basis.frequencies.size) * 1e-3
    qdot0 = rng.normal(size=basis.frequencies.size) * 1e-2
    omega = basis.frequencies
    for method in ("held", "exact"):
        response = simulate_gust(
            basis, station_loads, 0.0, ALPHA0, 1e-3, 0.5, method,
            initial_q=q0, initial_qdot=qdot0,
        )
        energy = modal_energy(response.modal_q, response.modal_qdot, omega)
        np.testing.assert_allclose(energy, energy[0], rtol=1e-11)
        t = response.time[:, None]
        safe = np.where(omega > 0, omega, 1.0)
        sin_over_omega = np.where(omega > 0, np.sin(omega * t) / safe, t)
        q_closed = q0 * np.cos(omega * t) + qdot0 * sin_over_omega
        np.testing.assert_allclose(response.modal_q, q_closed, rtol=0, atol=1e-12)


def _rigid_vehicle():
    x = np.array([0.5, 2.0, 3.5, 5.0])
    mass = np.array([10.0, 20.0, 20.0, 15.0])
    inertia = np.array([0.5, 1.0, 1.0, 0.8])
    # Nose lift and tail fins: centre of pressure aft of the centre of mass (statically stable).
    station_loads = loads(x, np.array([2.0, 0.0, 0.0, 6.0]), np.array([0.1, 0.0, 0.0, -0.2]))
    return x, mass, inertia, rigid_basis(x, mass, inertia), station_loads


def test_rigid_stable_vehicle_oscillates_in_pitch_at_sqrt_lambda_app():
    x, mass, inertia, basis, station_loads = _rigid_vehicle()
    lam = 5000.0
    ops = modal_operators(basis, station_loads)
    a_pp = ops.stiffness[1, 1]
    # Independent closed form: I_cg θ̈ = −λ C_Nα (x_cp − x_cg) θ + ..., so ω² = λ C_Nα Δx / I_cg.
    x_cg = np.sum(mass * x) / mass.sum()
    i_cg = np.sum(mass * (x - x_cg) ** 2) + inertia.sum()
    static_margin = station_loads.x_cp - x_cg
    assert static_margin > 0
    omega_closed = math.sqrt(lam * station_loads.total_cn_alpha * static_margin / i_cg)
    assert math.sqrt(lam * a_pp) == pytest.approx(omega_closed, rel=1e-12)
    # The exact response: q_p = (b_p α0 / A_pp)(1 − cos ω t); the nose incidence follows.
    response = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 3.0, method="exact")
    q_p = ops.gust[1] * ALPHA0 / a_pp * (1.0 - np.cos(omega_closed * response.time))
    tolerance = 1e-10 * np.max(np.abs(q_p))
    np.testing.assert_allclose(response.modal_q[:, 1], q_p, rtol=0, atol=tolerance)
    # The held-load history, read by zero crossings, has the same period to O(Δt).
    held = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-4, 3.0, method="held")
    signal = held.nose_incidence - np.mean(held.nose_incidence)
    crossings = held.time[:-1][(signal[:-1] > 0) & (signal[1:] <= 0)]
    period = np.mean(np.diff(crossings))
    assert 2 * math.pi / period == pytest.approx(omega_closed, rel=2e-3)


def test_response_is_linear_in_alpha0(vehicle):
    basis, station_loads = vehicle
    one = simulate_gust(basis, station_loads, 2.0e5, math.radians(1.0), 1e-3, 0.018)
    five = simulate_gust(basis, station_loads, 2.0e5, math.radians(5.0), 1e-3, 0.018)
    np.testing.assert_allclose(five.deflection, 5.0 * one.deflection, rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"lambda_N": -1.0}, "lambda_N"),
        ({"lambda_N": float("nan")}, "lambda_N"),
        ({"time_step": 0.0}, "time_step"),
        ({"method": "rk4"}, "method"),
    ],
)
def test_bad_inputs_raise_input_error_naming_the_field(vehicle, kwargs, word):
    basis, station_loads = vehicle
    arguments = {"lambda_N": 1e4, "alpha0_rad": ALPHA0, "time_step": 1e-3, "method": "held"}
    arguments.update(kwargs)
    with pytest.raises(InputError, match=word):
        GustStepper(basis, station_loads, **arguments)


def test_mismatched_stations_are_refused(vehicle):
    basis, _ = vehicle
    other = loads(basis.stations_x[:-1], np.ones(basis.stations_x.size - 1))
    with pytest.raises(InputError, match="stations"):
        simulate_gust(basis, other, 1e4, ALPHA0, 1e-3, 0.018)


# --- launchdiv respond, on the sample vehicle file with stand-in loads and modes ------------


@pytest.fixture
def stand_in(monkeypatch):
    """Replace the panel-method and TMM factories by the stand-in (plumbing tests only)."""
    from aeroelastic_cases import stand_in_prepared

    from launchdiv_ros.core import pipeline

    monkeypatch.setattr(pipeline, "prepare", lambda vehicle, *a, **k: stand_in_prepared(vehicle))


def test_cli_respond_json_document(stand_in, capsys, tmp_path):
    import json

    from aeroelastic_cases import stand_in_prepared

    from launchdiv_ros.cli import main
    from launchdiv_ros.cli.common import SAMPLE_VEHICLE, load_config

    plot = tmp_path / "response.png"
    code = main(["respond", str(SAMPLE_VEHICLE), "--lambda", "8000", "--alpha-deg", "2",
                 "--json", "--plot", str(plot)])
    out = capsys.readouterr().out
    assert code == 0
    document = json.loads(out)
    assert set(document) == {
        "lambda_N", "alpha_deg", "time_s", "stations_x_m", "deflection_m", "local_incidence_rad"
    }
    assert document["lambda_N"] == 8000.0
    assert document["alpha_deg"] == pytest.approx(2.0, rel=1e-14)
    assert len(document["time_s"]) == 19
    assert np.shape(document["deflection_m"]) == (19, 10)
    # The document is the response of the stand-in inputs, value for value.
    prepared = stand_in_prepared(load_config(str(SAMPLE_VEHICLE)))
    direct = simulate_gust(prepared.basis, prepared.loads, 8000.0, math.radians(2.0), 1e-3, 0.018)
    np.testing.assert_allclose(document["local_incidence_rad"], direct.local_incidence, rtol=1e-15)
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("value", ["abc", "nan", "-1"])
def test_cli_respond_bad_lambda_exits_2_naming_it(capsys, value):
    from launchdiv_ros.cli import main
    from launchdiv_ros.cli.common import SAMPLE_VEHICLE

    code = main(["respond", str(SAMPLE_VEHICLE), f"--lambda={value}"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--lambda" in err and "Traceback" not in err
