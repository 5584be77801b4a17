"""Gust response by modal superposition (docs/method.md §1), on analytic bases built in the test."""

from __future__ import annotations

import math
from types import SimpleNamespace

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


def _advance_mode(q, qdot, w, load, dt):
    """One mode advanced exactly under a constant load over dt (elastic and rigid closed forms)."""
    if w == 0.0:
        return q + qdot * dt + load * dt**2 / 2, qdot + load * dt
    d = load / w**2
    return ((q - d) * math.cos(w * dt) + qdot / w * math.sin(w * dt) + d,
            -w * (q - d) * math.sin(w * dt) + qdot * math.cos(w * dt))


def _station_loads(station_loads, y_shape, psi_shape, lam, alpha):
    """Q_k = Σ_j (F_j y_jk − M_j ψ_jk) written out station by station."""
    force = lam * station_loads.cn_alpha * alpha
    moment = lam * station_loads.reference_length * station_loads.cm_alpha * alpha
    return np.array([np.sum(force * y_shape[k] - moment * psi_shape[k])
                     for k in range(y_shape.shape[0])])


def test_held_stepping_is_the_papers_mode_by_mode_recurrence(vehicle):
    """The paper's scheme written out station by station and mode by mode, independently of the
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
    response = simulate_gust(basis, station_loads, lam, ALPHA0, dt, steps * dt, method="held")
    scale = np.max(np.abs(np.array(expected) - ALPHA0))
    assert scale > 1e-3  # the loads really moved the vehicle
    np.testing.assert_allclose(response.local_incidence, np.array(expected), rtol=0,
                               atol=1e-11 * max(1.0, scale))


def test_averaged_stepping_is_the_trapezoidal_mode_by_mode_recurrence(vehicle):
    """The averaged loads written out station by station and mode by mode: each step solved by
    fixed-point iteration on x₊ = advance(x, ½(Q(x) + Q(x₊))), independently of the stepper's
    one linear solve; with and without the aerodynamic damping."""
    basis, station_loads = vehicle
    lam, dt, steps = 2.0e5, 1e-3, 18
    omega = np.asarray(basis.frequencies)
    y_shape, psi_shape = np.asarray(basis.deflection), np.asarray(basis.slope)
    for speed in (None, 150.0):
        def incidence(q, qdot, speed=speed):
            alpha = ALPHA0 - psi_shape.T @ q
            return alpha if speed is None else alpha - (y_shape.T @ qdot) / speed

        q, qdot = np.zeros(omega.size), np.zeros(omega.size)
        expected = [incidence(q, qdot)]
        for _ in range(steps):
            start = _station_loads(station_loads, y_shape, psi_shape, lam, incidence(q, qdot))
            end = start
            for _iteration in range(200):
                mean = 0.5 * (start + end)
                moved = [_advance_mode(q[k], qdot[k], w, mean[k], dt) for k, w in enumerate(omega)]
                q_new = np.array([m[0] for m in moved])
                qdot_new = np.array([m[1] for m in moved])
                new_end = _station_loads(station_loads, y_shape, psi_shape, lam,
                                         incidence(q_new, qdot_new))
                if np.max(np.abs(new_end - end)) <= 1e-14 * np.max(np.abs(new_end)):
                    break
                end = new_end
            q, qdot = q_new, qdot_new
            expected.append(incidence(q, qdot))
        response = simulate_gust(basis, station_loads, lam, ALPHA0, dt, steps * dt,
                                 method="averaged", flight_speed=speed)
        scale = np.max(np.abs(np.array(expected) - ALPHA0))
        assert scale > 1e-3
        np.testing.assert_allclose(response.local_incidence, np.array(expected), rtol=0,
                                   atol=1e-11 * max(1.0, scale))


def test_default_method_is_averaged(vehicle):
    from launchdiv_ros.core.response import DEFAULT_METHOD, METHODS

    basis, station_loads = vehicle
    assert DEFAULT_METHOD == METHODS[0] == "averaged" and set(METHODS) == {
        "averaged", "held", "exact"}
    default = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.018)
    averaged = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.018, "averaged")
    assert default.method == "averaged"
    np.testing.assert_array_equal(default.local_incidence, averaged.local_incidence)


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


@pytest.mark.parametrize("speed", [None, 150.0], ids=["undamped", "aero-damping"])
def test_averaged_loads_converge_at_second_order_in_the_step(vehicle, speed):
    """Loads averaged over the step (trapezoidal): global error O(Δt²) against the exact
    propagator; measured 2.02, 1.98, 1.99 (undamped), 20 times smaller than the held loads'
    error at Δt = 1 ms (1.7e-5 rad undamped, 5e-4 rad with U∞ = 150 m/s)."""
    basis, station_loads = vehicle
    exact = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, 1e-3, 0.016, method="exact",
                          flight_speed=speed)
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        run = simulate_gust(basis, station_loads, 2.0e5, ALPHA0, dt, 0.016, method="averaged",
                            flight_speed=speed)
        stride = round(1e-3 / dt)
        errors.append(np.max(np.abs(run.local_incidence[::stride] - exact.local_incidence)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 2.0, atol=0.1)
    assert errors[0] < 0.01 * ALPHA0


def test_averaged_step_is_neutral_where_held_gains_energy(vehicle):
    """Below the boundary the exact one-step map has every eigenvalue on the unit circle; the
    averaged map keeps them there to round-off, the held map pushes them out (growth
    ln ρ/Δt > 0: spurious energy)."""
    basis, station_loads = vehicle
    for lam in (2.0e4, 1.0e5, 2.0e5):  # the exact divergence boundary is 2.21e5 N
        radius = {}
        for method in ("averaged", "held", "exact"):
            phi, _ = GustStepper(basis, station_loads, lam, ALPHA0, 1e-3, method).step_map
            radius[method] = float(np.max(np.abs(np.linalg.eigvals(phi))))
        assert abs(radius["exact"] - 1.0) < 1e-12
        assert abs(radius["averaged"] - 1.0) < 1e-12
        assert radius["held"] > 1.0 + 1e-6


def test_free_vibration_conserves_modal_energy_and_follows_the_closed_form():
    x = np.linspace(0.2, 3.8, 6)
    mass = np.array([5.0, 8.0, 8.0, 8.0, 8.0, 12.0])
    basis = beam_basis(x, mass, mass * 0.05, np.full(5, 3.0e5))
    station_loads = loads(x, np.linspace(1.0, 3.0, 6))
    rng = np.random.default_rng(7)
    q0 = rng.normal(size=basis.frequencies.size) * 1e-3
    qdot0 = rng.normal(size=basis.frequencies.size) * 1e-2
    omega = basis.frequencies
    for method in ("held", "exact", "averaged"):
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


@pytest.mark.parametrize("method", ["averaged", "held", "exact"])
def test_energy_without_air_drifts_less_than_1e_9_over_3_s(method):
    """λ = 0: the modes are free; 3 s at Δt = 1 ms (3000 steps) keep Σ ½(q̇² + ω² q²) to 1e-9
    relative (measured 2e-13 for the averaged and held maps, 1e-11 for the exponential)."""
    x = np.linspace(0.2, 3.8, 6)
    mass = np.array([5.0, 8.0, 8.0, 8.0, 8.0, 12.0])
    basis = beam_basis(x, mass, mass * 0.05, np.full(5, 3.0e5))
    station_loads = loads(x, np.linspace(1.0, 3.0, 6))
    rng = np.random.default_rng(11)
    response = simulate_gust(basis, station_loads, 0.0, ALPHA0, 1e-3, 3.0, method,
                             initial_q=rng.normal(size=basis.frequencies.size) * 1e-3,
                             initial_qdot=rng.normal(size=basis.frequencies.size) * 1e-2)
    energy = modal_energy(response.modal_q, response.modal_qdot, basis.frequencies)
    assert np.max(np.abs(energy - energy[0])) < 1e-9 * energy[0]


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
    # Round-off relative to the largest deflection: an entry near zero cannot hold 1e-12 of itself.
    np.testing.assert_allclose(five.deflection, 5.0 * one.deflection, rtol=1e-12,
                               atol=1e-13 * float(np.max(np.abs(five.deflection))))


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
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.cli import main
    from launchdiv_ros.cli.common import load_config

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
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.cli import main

    code = main(["respond", str(SAMPLE_VEHICLE), f"--lambda={value}"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--lambda" in err and "Traceback" not in err


# --- aerodynamic damping: the plunge term −ẏ/U∞ in the local incidence -------------------


def _pitch_only(cn_alpha, cm_alpha):
    """A rigid vehicle with its pitch mode alone (about the centre of mass), and its loads."""
    from aeroelastic_cases import rigid_modes

    x = np.array([0.5, 2.0, 3.5, 5.0])
    mass = np.array([10.0, 20.0, 20.0, 15.0])
    inertia = np.array([0.5, 1.0, 1.0, 0.8])
    y, psi = rigid_modes(x, mass, inertia)
    basis = SimpleNamespace(stations_x=x, frequencies=np.zeros(1), deflection=y[1:],
                            slope=psi[1:])
    return x, mass, inertia, basis, loads(x, np.asarray(cn_alpha), np.asarray(cm_alpha))


def _pitch_closed_form(x, mass, inertia, station_loads, lam, speed):
    """I θ̈ = Σ_j [−(x_j − x_cg) F_j + M_j] with α_j = α0 + θ + (x_j − x_cg) θ̇/U∞ (θ nose-up;
    a station ahead of the centre of mass rises when the nose does): θ̈ + 2σ θ̇ + ω0² θ = −ω0² α0,
    written from the vehicle's numbers alone. Returns (ω0², σ)."""
    x_cg = np.sum(mass * x) / mass.sum()
    arm = x - x_cg
    i_cg = np.sum(mass * arm**2) + inertia.sum()
    d = station_loads.reference_length
    cn, cm = station_loads.cn_alpha, station_loads.cm_alpha
    omega0_sq = lam * (np.sum(arm * cn) - d * np.sum(cm)) / i_cg
    sigma = 0.5 * lam * (np.sum(cn * arm**2) - d * np.sum(cm * arm)) / (speed * i_cg)
    return float(omega0_sq), float(sigma)


def test_rigid_pitch_with_aero_damping_has_the_closed_form_frequency_and_decay():
    from launchdiv_ros.core.stability import state_eigenvalues

    x, mass, inertia, basis, station_loads = _pitch_only([2.0, 0.0, 0.0, 6.0],
                                                         [0.1, 0.0, 0.0, -0.2])
    lam, speed = 5000.0, 120.0
    omega0_sq, sigma = _pitch_closed_form(x, mass, inertia, station_loads, lam, speed)
    assert omega0_sq > 0 and sigma > 0 and sigma**2 < omega0_sq  # stable, under-damped
    damped = math.sqrt(omega0_sq - sigma**2)
    ops = modal_operators(basis, station_loads, speed)
    roots = np.sort_complex(state_eigenvalues(ops, lam))
    expected = np.sort_complex(np.array([-sigma - 1j * damped, -sigma + 1j * damped]))
    np.testing.assert_allclose(roots, expected, rtol=1e-12)
    # The exact response: θ(t) = −α0 [1 − e^{−σt}(cos ω_d t + σ/ω_d sin ω_d t)], and every
    # station's incidence α_j = α0 + θ + (x_j − x_cg) θ̇/U∞.
    response = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 2.0, method="exact",
                             flight_speed=speed)
    t = response.time
    decay = np.exp(-sigma * t)
    theta = -ALPHA0 * (1.0 - decay * (np.cos(damped * t) + sigma / damped * np.sin(damped * t)))
    theta_dot = -ALPHA0 * decay * (omega0_sq / damped) * np.sin(damped * t)
    x_cg = np.sum(mass * x) / mass.sum()
    alpha = ALPHA0 + theta[:, None] + (x - x_cg)[None, :] * theta_dot[:, None] / speed
    np.testing.assert_allclose(response.local_incidence, alpha, rtol=0, atol=1e-12)
    # The averaged loads follow it to O(Δt²).
    averaged = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 2.0, method="averaged",
                             flight_speed=speed)
    assert np.max(np.abs(averaged.local_incidence - alpha)) < 1e-4 * ALPHA0


def test_rigid_pitch_recovers_the_undamped_limit():
    from launchdiv_ros.core.stability import state_eigenvalues

    x, mass, inertia, basis, station_loads = _pitch_only([2.0, 0.0, 0.0, 6.0],
                                                         [0.1, 0.0, 0.0, -0.2])
    lam = 5000.0
    omega0_sq, _ = _pitch_closed_form(x, mass, inertia, station_loads, lam, 1.0)
    undamped = state_eigenvalues(modal_operators(basis, station_loads), lam)
    np.testing.assert_allclose(np.sort(undamped.imag), [-math.sqrt(omega0_sq),
                                                        math.sqrt(omega0_sq)], rtol=1e-12)
    np.testing.assert_array_equal(undamped.real, 0.0)
    for speed in (1e6, 1e9):
        roots = state_eigenvalues(modal_operators(basis, station_loads, speed), lam)
        _, sigma = _pitch_closed_form(x, mass, inertia, station_loads, lam, speed)
        np.testing.assert_allclose(roots.real, -sigma, rtol=1e-9)
        np.testing.assert_allclose(np.sort(roots.imag), np.sort(undamped.imag), rtol=1e-9)
    # The response tends to the undamped one as 1/U∞.
    none = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 1.0, "exact")
    gaps = []
    for speed in (1e7, 1e9):
        far = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 1.0, "exact",
                            flight_speed=speed)
        gaps.append(np.max(np.abs(far.local_incidence - none.local_incidence)))
        assert far.flight_speed == speed
    assert none.flight_speed is None
    assert gaps[1] < 1e-6 * ALPHA0
    assert gaps[0] / gaps[1] == pytest.approx(100.0, rel=0.05)


def test_aero_damping_removes_energy_from_a_stable_vehicle(vehicle):
    """Below the boundary the damped response settles: the one-step maps of every method have
    a spectral radius below 1 but for the neutral flight-path root (rigid heave and pitch
    together, leaving every incidence unchanged), and the exact response's oscillation about
    its final state decays."""
    basis, station_loads = vehicle
    lam, speed = 1.0e5, 272.0
    # Δt resolves the highest mode (9.6e3 rad/s) for the averaged loads; at Δt = 1 ms (ωΔt = 9.6)
    # their map has a slow spurious growth (0.7 1/s) in the damped system (docs/method.md §1).
    for method, dt in (("averaged", 1e-4), ("exact", 1e-3)):
        phi, _ = GustStepper(basis, station_loads, lam, ALPHA0, dt, method,
                             flight_speed=speed).step_map
        radii = np.sort(np.abs(np.linalg.eigvals(phi)))[::-1]
        assert radii[0] < 1.0 + 1e-8  # the neutral roots (rigid translation, flight path)
        assert radii[2] < 1.0 - 1e-6  # everything else decays
    run = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 3.0, "exact",
                        flight_speed=speed)
    swing = np.max(np.abs(np.diff(run.local_incidence, axis=0)), axis=1)
    assert np.max(swing[-500:]) < 1e-2 * np.max(swing[:500])  # measured 2e-3


def test_flight_speed_is_checked():
    *_, basis, station_loads = _pitch_only([2.0, 0.0, 0.0, 6.0], [0.0, 0.0, 0.0, 0.0])
    for bad in (0.0, -3.0, float("nan")):
        with pytest.raises(InputError, match="flight_speed"):
            modal_operators(basis, station_loads, bad)
    ops = modal_operators(basis, station_loads, 100.0)
    with pytest.raises(InputError, match="flight_speed"):
        GustStepper(basis, station_loads, 1e3, ALPHA0, 1e-3, operators=ops, flight_speed=50.0)
    assert GustStepper(basis, station_loads, 1e3, ALPHA0, 1e-3, operators=ops).flight_speed == 100
