"""The paper's slope criterion, λ sweep, λ_div interpolation and α study (docs/method.md §2), and
how the criterion compares with the exact boundary (§4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
from aeroelastic_cases import slender_vehicle, soft_vehicle

from launchdiv_ros.core import timing
from launchdiv_ros.core.divergence import (
    OnlineSlopeCriterion,
    SweepRun,
    alpha_study,
    divergence_sweep,
    interpolate_lambda_div,
    margin_percent,
    slope_criterion,
    suggest_range,
)
from launchdiv_ros.core.errors import InputError
from launchdiv_ros.core.pipeline import AGREEMENT_TOLERANCE, run_divergence, run_response
from launchdiv_ros.core.response import METHODS, simulate_gust
from launchdiv_ros.core.stability import stability_boundary

ALPHA0 = math.radians(5.0)
# The paper's Table 1 (α0 = 5°, t ≈ 0.015 s): λ, φ_nose, φ_tail, φ_average, Δφ.
TABLE_1 = (
    (8000.0, 0.0830, 0.0801, 0.0816, -0.0057),
    (8500.0, 0.0870, 0.0823, 0.0846, -0.0027),
    (9000.0, 0.0918, 0.0847, 0.0883, 0.0010),
)
# The synthetic vehicle's Δφ changes sign between these λ (N); see aeroelastic_cases.
SWEEP = (1.6e5, 2.0e5, 2.2e5, 2.4e5, 2.6e5, 2.8e5)


@pytest.fixture(scope="module")
def vehicle():
    basis, station_loads, _ = slender_vehicle()
    return basis, station_loads


def test_table_1_interpolates_to_8865_n_and_an_11_percent_margin():
    lambda_div = interpolate_lambda_div([(lam, dphi) for lam, *_, dphi in TABLE_1])
    # 8500 + 0.0027/0.0037·500 = 8864.86 N (the paper rounds to 8865).
    assert lambda_div == pytest.approx(8865.0, abs=1.0)
    assert margin_percent(lambda_div, 8000.0) == pytest.approx(11.0, abs=0.3)


def test_table_1_rows_through_the_criterion():
    """Histories whose nose/tail pass the table's values at 0.015 s give the table's verdicts."""
    runs = []
    for lam, nose, tail, average, dphi in TABLE_1:
        time = np.array([0.0, 0.010, 0.020])
        # Linear in time through the table's value at 0.015 s (interpolated, not a sample).
        nose_t = ALPHA0 + (nose - ALPHA0) * time / 0.015
        tail_t = ALPHA0 + (tail - ALPHA0) * time / 0.015
        history = np.column_stack((nose_t, 0.5 * (nose_t + tail_t), tail_t))
        criterion = slope_criterion(time, history, math.radians(5.0), 0.015)
        assert criterion.phi_nose == pytest.approx(nose, abs=1e-12)
        assert criterion.phi_average == pytest.approx(average, abs=6e-5)  # the table's rounding
        assert criterion.phi_initial == pytest.approx(0.0873, abs=5e-5)
        assert criterion.delta_phi == pytest.approx(dphi, abs=1e-4)
        assert criterion.state == ("stable" if dphi < 0 else "unstable")
        runs.append(SweepRun(lam, criterion))
    assert interpolate_lambda_div(runs) == pytest.approx(8865.0, abs=25.0)


@pytest.mark.parametrize(("method", "speed"), [(m, None) for m in METHODS] + [("averaged", 272.0)])
def test_offline_and_online_criteria_agree_bit_for_bit(vehicle, method, speed):
    basis, station_loads = vehicle
    response = simulate_gust(basis, station_loads, 2.2e5, ALPHA0, 1e-3, 0.018, method,
                             flight_speed=speed)
    for compare_time in (0.015, 0.0153, 0.0):
        offline = slope_criterion(
            response.time, response.local_incidence, ALPHA0, compare_time
        )
        online = OnlineSlopeCriterion(ALPHA0, compare_time)
        results = [online.update(t, row) for t, row in zip(
            response.time, response.local_incidence, strict=True
        )]
        produced = [r for r in results if r is not None]
        assert produced == [offline]
        first = next(i for i, r in enumerate(results) if r is not None)
        assert response.time[first] >= compare_time
        assert first == 0 or response.time[first - 1] < compare_time
        assert online.result == offline


def test_criterion_interpolates_linearly_between_samples():
    time = np.array([0.0, 0.01, 0.02])
    history = np.column_stack((0.1 + 2.0 * time, np.zeros(3), 0.1 - 3.0 * time))
    criterion = slope_criterion(time, history, 0.1, 0.0137)
    assert criterion.phi_nose == pytest.approx(0.1 + 2.0 * 0.0137, rel=1e-14)
    assert criterion.phi_tail == pytest.approx(0.1 - 3.0 * 0.0137, rel=1e-14)
    assert criterion.delta_phi == pytest.approx(-0.5 * 0.0137, rel=1e-12)
    assert criterion.stable


def test_criterion_refuses_bad_inputs():
    time = np.array([0.0, 0.01])
    history = np.full((2, 3), 0.1)
    with pytest.raises(InputError, match="compare_time"):
        slope_criterion(time, history, 0.1, 0.02)
    with pytest.raises(InputError, match="alpha0_rad"):
        slope_criterion(time, history, 0.0, 0.005)
    online = OnlineSlopeCriterion(0.1, 0.005)
    with pytest.raises(InputError, match="compare_time"):
        online.update(0.01, history[0])


def test_sweep_brackets_and_interpolates_the_sign_change(vehicle):
    basis, station_loads = vehicle
    sweep = divergence_sweep(basis, station_loads, SWEEP, ALPHA0, 1e-3, 0.018, 0.015, 2.0e5)
    assert sweep.bracketed
    states = [run.stable for run in sweep.runs]
    first_unstable = states.index(False)
    lam_s, lam_u = SWEEP[first_unstable - 1], SWEEP[first_unstable]
    assert lam_s < sweep.lambda_div < lam_u
    assert sweep.margin_percent == pytest.approx(
        100 * (sweep.lambda_div - 2.0e5) / 2.0e5, rel=1e-12
    )

    # Independently: the zero of Δφ(λ) found by Brent on direct simulations. Δφ is smooth and
    # nearly linear across one bracket, so the paper's interpolation lands within 2 % of it.
    def delta_phi(lam):
        response = simulate_gust(basis, station_loads, lam, ALPHA0, 1e-3, 0.018)
        return slope_criterion(response.time, response.local_incidence, ALPHA0, 0.015).delta_phi

    root = scipy.optimize.brentq(delta_phi, lam_s, lam_u, xtol=1.0)
    assert sweep.lambda_div == pytest.approx(root, rel=0.02)


def test_unbracketed_sweep_gives_no_lambda_div_and_a_range(vehicle):
    basis, station_loads = vehicle
    low = divergence_sweep(basis, station_loads, (5e4, 1e5), ALPHA0, 1e-3, 0.018, 0.015, 8e4)
    assert not low.bracketed
    assert low.lambda_div is None
    assert low.margin_percent is None
    start, stop = low.suggested_range
    assert start >= 1e5 and stop > start
    high = divergence_sweep(basis, station_loads, (3e5, 3.5e5), ALPHA0, 1e-3, 0.018, 0.015, 8e4)
    assert not high.bracketed and high.lambda_div is None
    start, stop = high.suggested_range
    assert stop <= 3e5 and 0 < start < stop
    # The suggestions are useful: rerunning across them brackets the change.
    for suggestion in (low.suggested_range, high.suggested_range):
        rerun = divergence_sweep(
            basis, station_loads, np.linspace(*suggestion, 12), ALPHA0, 1e-3, 0.018, 0.015, 8e4
        )
        assert rerun.bracketed


def test_suggest_range_on_pairs_never_returns_for_a_bracketed_set():
    runs = [SweepRun(lam, _fake(dphi)) for lam, *_, dphi in TABLE_1]
    assert suggest_range(runs) is None


def _fake(delta_phi):
    time = np.array([0.0, 0.02])
    history = np.full((2, 2), ALPHA0 + delta_phi)
    return slope_criterion(time, history, ALPHA0, 0.015)


def test_alpha_study_verdict_and_lambda_div_do_not_depend_on_alpha0(vehicle):
    basis, station_loads = vehicle
    alphas = [math.radians(a) for a in (1.0, 2.0, 5.0, -3.0)]
    study = alpha_study(basis, station_loads, SWEEP, alphas, 1e-3, 0.018, 0.015, 2.0e5)
    assert study.verdicts_agree
    assert study.normalised_spread < 1e-12
    assert study.lambda_div_spread < 1e-9 * study.sweeps[0].lambda_div
    ratios = np.array([[r.delta_phi / s.alpha0_rad for r in s.runs] for s in study.sweeps])
    # Round-off relative to the largest ratio: an entry near zero cannot hold 1e-11 of itself.
    np.testing.assert_allclose(ratios, np.tile(ratios[0], (4, 1)), rtol=1e-11,
                               atol=1e-12 * float(np.max(np.abs(ratios))))


def test_sweep_refuses_bad_lambda_lists(vehicle):
    basis, station_loads = vehicle
    for values in ((), (1e4, -1.0), (1e4, 1e4)):
        with pytest.raises(InputError, match="lambda_values"):
            divergence_sweep(basis, station_loads, values, ALPHA0, 1e-3, 0.018, 0.015, 8e3)
    with pytest.raises(InputError, match="compare_time"):
        divergence_sweep(basis, station_loads, (1e4,), ALPHA0, 1e-3, 0.018, 0.02, 8e3)
    with pytest.raises(InputError, match="reference_lambda"):
        divergence_sweep(basis, station_loads, (1e4,), ALPHA0, 1e-3, 0.018, 0.015, 0.0)


# --- the pipeline and the CLI, on the sample vehicle file with stand-in loads and modes -------

RUN_KEYS = {
    "lambda_N", "phi_nose_rad", "phi_tail_rad", "phi_average_rad", "phi_initial_rad",
    "delta_phi_rad", "state",
}
DOCUMENT_KEYS = {
    "alpha_deg", "compare_time_s", "runs", "lambda_div_N", "reference_lambda_N",
    "margin_percent", "bracketed", "stability_boundary",
    "compare_time_rule", "end_time_s", "time_step_s", "method", "aero_damping",
    "flight_speed_m_s", "verdict", "criterion_vs_boundary", "mach", "aero_method",
    "aero_coupling",
}


@pytest.fixture
def stand_in(monkeypatch):
    """Replace the panel-method and TMM factories by the stand-in (plumbing tests only)."""
    from aeroelastic_cases import stand_in_prepared

    from launchdiv_ros.core import pipeline

    monkeypatch.setattr(pipeline, "prepare", lambda vehicle, *a, **k: stand_in_prepared(vehicle))


def _cli(capsys, *argv):
    from launchdiv_ros.cli import main

    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_divergence_json_has_the_exact_keys(stand_in, capsys, tmp_path):
    import json

    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    plot = tmp_path / "div.png"
    code, out, _ = _cli(
        capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda-range", "20000:50000:5000",
        "--json", "--plot", str(plot),
    )
    assert code == 0
    document = json.loads(out)
    assert set(document) == DOCUMENT_KEYS
    assert [run["lambda_N"] for run in document["runs"]] == [
        20000.0, 25000.0, 30000.0, 35000.0, 40000.0, 45000.0, 50000.0
    ]
    for run in document["runs"]:
        assert set(run) == RUN_KEYS
        assert run["state"] == ("stable" if run["delta_phi_rad"] < 0 else "unstable")
        assert run["phi_initial_rad"] == pytest.approx(math.radians(5.0), rel=1e-15)
    assert document["bracketed"] is True
    assert 30000.0 < document["lambda_div_N"] < 35000.0
    from launchdiv_ros.cli.common import load_config

    reference = load_config(str(SAMPLE_VEHICLE)).flight.reference_lambda
    assert document["reference_lambda_N"] == reference
    assert document["margin_percent"] == pytest.approx(
        100 * (document["lambda_div_N"] - reference) / reference, rel=1e-12
    )
    assert set(document["stability_boundary"]) == {"lambda_N", "kind", "margin_percent",
                                                   "frequency_rad_s"}
    assert document["stability_boundary"]["kind"] in ("divergence", "flutter")
    assert plot.stat().st_size > 10_000
    # The times actually used and the rule that chose them; the stepping.
    assert document["compare_time_s"] == 0.015
    assert document["compare_time_rule"] == "fixed in the vehicle file"
    assert (document["end_time_s"], document["time_step_s"]) == (0.018, 0.001)
    assert document["method"] == "averaged"
    assert document["aero_damping"] is False and document["flight_speed_m_s"] is None
    assert document["aero_coupling"] == "strip"  # the vehicle file's default
    # The verdict and its margin use the exact boundary; the criterion's distance to it.
    boundary = document["stability_boundary"]
    assert document["verdict"] == {"source": "stability_boundary", "lambda_N": boundary["lambda_N"],
                                   "kind": boundary["kind"],
                                   "margin_percent": boundary["margin_percent"]}
    assert boundary["margin_percent"] == pytest.approx(
        100 * (boundary["lambda_N"] - reference) / reference, rel=1e-12)
    agreement = document["criterion_vs_boundary"]
    assert agreement["tolerance"] == AGREEMENT_TOLERANCE
    assert agreement["relative_difference"] == pytest.approx(
        (document["lambda_div_N"] - boundary["lambda_N"]) / boundary["lambda_N"], rel=1e-12)
    assert agreement["agree"] == (abs(agreement["relative_difference"]) <= AGREEMENT_TOLERANCE)


def test_cli_divergence_not_bracketed_says_so(stand_in, capsys):
    import json

    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    code, out, _ = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda", "8000,8500",
                        "--json")
    assert code == 0
    document = json.loads(out)
    assert document["bracketed"] is False
    assert document["lambda_div_N"] is None and document["margin_percent"] is None
    code, out, _ = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda", "8000,8500")
    assert code == 0
    assert "not bracketed" in out and "--lambda-range" in out
    assert "exact stability boundary" in out


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--lambda", "8000,abc"),
        ("--lambda", "8000,,9000"),
        ("--lambda", "-5"),
        ("--lambda-range", "1000:2000"),
        ("--lambda-range", "1000:2000:0"),
        ("--lambda-range", "3000:2000:100"),
        ("--lambda-range", "a:2000:100"),
        ("--alpha-deg", "five"),
    ],
)
def test_cli_divergence_malformed_values_exit_2_naming_the_option(capsys, option, value):
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    code, out, err = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), option, value)
    assert code == 2
    assert option in err and "Traceback" not in err
    assert out == ""


def test_lambda_range_is_inclusive_of_stop():
    from launchdiv_ros.cli.divergence import parse_lambda_list, parse_lambda_range

    assert parse_lambda_range("6000:12000:500") == [6000.0 + 500.0 * i for i in range(13)]
    assert parse_lambda_range("0.1:0.3:0.1") == pytest.approx([0.1, 0.2, 0.3], rel=1e-12)
    assert parse_lambda_list("8000, 8500,9000") == [8000.0, 8500.0, 9000.0]


# --- the sample vehicle through the real factories (TMM modes, panel loads) ----------------------


@pytest.fixture(scope="module")
def sample():
    """The sample vehicle, its panel loads and TMM modes, computed once for this module."""
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.cli.common import load_config
    from launchdiv_ros.core.pipeline import prepare

    vehicle = load_config(str(SAMPLE_VEHICLE))
    return vehicle, prepare(vehicle)


def test_sample_basis_and_loads_meet_the_contract(sample):
    vehicle, prepared = sample
    basis, station_loads = prepared.basis, prepared.loads
    assert basis.frequencies.size == vehicle.analysis.modes
    np.testing.assert_array_equal(basis.frequencies[:2], 0.0)
    assert np.all(np.diff(basis.frequencies[2:]) > 0) and basis.frequencies[2] > 0
    np.testing.assert_allclose(basis.slope[0], 0.0, atol=1e-12)  # index 0: translation
    np.testing.assert_allclose(station_loads.stations_x, vehicle.structure.x, rtol=1e-12)
    s = vehicle.structure
    generalised = np.sum(s.mass * basis.deflection**2 + s.rotary_inertia * basis.slope**2, axis=1)
    np.testing.assert_allclose(generalised, 1.0, rtol=1e-9)


def test_sample_default_sweep_brackets_lambda_div(sample):
    vehicle, prepared = sample
    report = run_divergence(vehicle, prepared=prepared)
    sweep = report.sweep
    assert sweep.bracketed, [(r.lambda_N, r.delta_phi) for r in sweep.runs]
    values = vehicle.analysis.lambda_values
    assert values[0] < sweep.lambda_div < values[-1]
    assert sweep.margin_percent == pytest.approx(
        100 * (sweep.lambda_div - vehicle.flight.reference_lambda)
        / vehicle.flight.reference_lambda, rel=1e-12
    )
    # The Δφ at λ_div, simulated directly, is small against its neighbours (linear interpolation).
    response = run_response(vehicle, sweep.lambda_div, prepared=prepared)
    at_div = slope_criterion(response.time, response.local_incidence, response.alpha0_rad,
                             vehicle.analysis.compare_time).delta_phi
    neighbours = min(abs(r.delta_phi) for r in sweep.runs)
    assert abs(at_div) <= max(neighbours, 1e-12) * 1.01 + 0.05 * abs(
        sweep.runs[0].delta_phi - sweep.runs[-1].delta_phi
    )
    # The α study: the verdicts and λ_div do not depend on α0.
    study = report.alpha_study
    assert study is not None and study.verdicts_agree
    assert study.normalised_spread < 1e-12
    assert study.lambda_div_spread < 1e-9 * sweep.lambda_div
    # The exact boundary is reported with its kind, or with the reason there is none.
    boundary = report.boundary
    assert (boundary.lambda_N is None) == (boundary.kind is None)
    assert boundary.reason
    # The verdict uses the boundary; at the sample's fixed 15 ms the criterion is 28 % below it.
    assert report.verdict.source == "stability_boundary"
    assert report.verdict.lambda_N == boundary.lambda_N
    assert report.agreement.agree is False and report.agreement.warning
    assert report.compare_time_rule == "fixed in the vehicle file"


def test_tmm_basis_and_hermite_basis_give_the_same_sweep():
    """The TMM basis of the sample structure against this file's Hermite-element basis:
    the sweep is basis-independent (mode signs do not matter) to round-off."""
    from aeroelastic_cases import stand_in_prepared
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    from launchdiv_ros.cli.common import load_config
    from launchdiv_ros.core.modal import modal_basis
    from launchdiv_ros.core.pipeline import Prepared

    vehicle = load_config(str(SAMPLE_VEHICLE))
    hermite = stand_in_prepared(vehicle)
    tmm = Prepared(hermite.loads, modal_basis(vehicle.structure, count=vehicle.analysis.modes))
    values = np.arange(20000.0, 50001.0, 5000.0)
    one = run_divergence(vehicle, values, prepared=hermite, with_alpha_study=False)
    two = run_divergence(vehicle, values, prepared=tmm, with_alpha_study=False)
    assert one.sweep.bracketed
    assert two.sweep.lambda_div == pytest.approx(one.sweep.lambda_div, rel=1e-9)
    assert two.boundary.lambda_N == pytest.approx(one.boundary.lambda_N, rel=1e-9)
    for a, b in zip(one.sweep.runs, two.sweep.runs, strict=True):
        assert b.delta_phi == pytest.approx(a.delta_phi, rel=1e-9, abs=1e-14)


def test_cli_divergence_warns_on_one_line_when_the_criterion_misses_the_boundary(stand_in,
                                                                                 capsys):
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    code, out, err = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda-range",
                          "20000:50000:5000")
    assert code == 0
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("launchdiv: warning: the slope criterion's"), err
    assert "the verdict uses the boundary" in lines[0]
    assert "t_compare = 0.015 s (fixed in the vehicle file)" in out
    assert "λ_div = " in out and "exact stability boundary: λ = " in out
    assert "criterion vs boundary: " in out and "OUTSIDE ±5 %" in out
    assert "verdict: λ = " in out and "(exact boundary of the linear model" in out
    # The same warning with --json, on stderr; stdout is the document alone.
    code, out, err = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda-range",
                          "20000:50000:5000", "--json")
    assert code == 0 and "launchdiv: warning: the slope criterion's" in err
    import json

    assert json.loads(out)["criterion_vs_boundary"]["agree"] is False


def test_cli_aero_damping_on_divergence_and_respond(stand_in, capsys):
    import json

    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    code, out, _ = _cli(capsys, "divergence", str(SAMPLE_VEHICLE), "--lambda", "30000,60000",
                        "--aero-damping", "--json")
    assert code == 0
    document = json.loads(out)
    assert document["aero_damping"] is True
    assert document["flight_speed_m_s"] == pytest.approx(0.8 * 340.294)
    code, out, _ = _cli(capsys, "respond", str(SAMPLE_VEHICLE), "--lambda", "30000",
                        "--aero-damping")
    assert code == 0 and "aerodynamic damping (U∞ = 272.2 m/s)" in out


def test_cli_aero_damping_at_mach_0_is_one_line_exit_2(stand_in, capsys, tmp_path):
    from samples import LEGACY_SAMPLE as SAMPLE_VEHICLE

    text = SAMPLE_VEHICLE.read_text().replace("mach: 0.8", "mach: 0.0")
    path = tmp_path / "at_rest.yaml"
    path.write_text(text)
    for command in (["divergence", str(path)], ["respond", str(path), "--lambda", "100"]):
        code, out, err = _cli(capsys, *command, "--aero-damping")
        lines = [line for line in err.splitlines() if line.strip()]
        assert code == 2 and len(lines) == 1, err
        assert "--aero-damping" in lines[0] and "flight.mach > 0" in lines[0]
        assert out == ""


# --- the compare time against the exact boundary, on vehicles of different stiffness --------


def _criterion_lambda_div(basis, station_loads, values, compare_time):
    end = max(timing.END_TIME_FACTOR * compare_time, 0.018)
    return divergence_sweep(basis, station_loads, values, ALPHA0, 1e-3, end, compare_time, 1.0,
                            keep_responses=False).lambda_div


@pytest.mark.parametrize("case", ["stiff", "soft"])
def test_auto_compare_time_tracks_the_boundary_and_15_ms_does_not_on_a_soft_vehicle(case):
    """docs/method.md §4: read at 1.105 first elastic periods, the criterion lands within
    AGREEMENT_TOLERANCE of the exact boundary (measured +1.1 % stiff, +3.3 % soft); read at the
    fixed 15 ms it still does on the stiff vehicle (T1 = 14 ms, the paper's) but calls the soft
    one (T1 = 0.21 s) stable far beyond its boundary (measured 28 times)."""
    basis, station_loads, _ = slender_vehicle() if case == "stiff" else soft_vehicle()
    boundary = stability_boundary(basis, station_loads, 1e8)
    assert boundary.kind == "divergence"
    lam_b = boundary.lambda_N
    period = 2 * math.pi / basis.frequencies[2]
    auto = timing.COMPARE_PERIODS * period
    near = np.linspace(0.9 * lam_b, 1.1 * lam_b, 11)
    at_auto = _criterion_lambda_div(basis, station_loads, near, auto)
    assert at_auto is not None
    assert abs(at_auto / lam_b - 1.0) < AGREEMENT_TOLERANCE
    if case == "stiff":
        assert period == pytest.approx(0.0140, abs=1e-4)
        at_15 = _criterion_lambda_div(basis, station_loads, near, 0.015)
        assert abs(at_15 / lam_b - 1.0) < AGREEMENT_TOLERANCE
    else:
        assert period == pytest.approx(0.2107, abs=1e-3)
        wide = np.linspace(0.5 * lam_b, 10.0 * lam_b, 20)
        assert _criterion_lambda_div(basis, station_loads, wide, 0.015) is None


def test_sample_criterion_at_auto_within_tolerance_and_at_15_ms_not(sample):
    _, prepared = sample
    basis, station_loads = prepared.basis, prepared.loads
    boundary = stability_boundary(basis, station_loads, 1e6)
    lam_b = boundary.lambda_N
    # 54,505 N on the default mesh with the fins' conditions at their midpoints in θ (55,544 N
    # with them at the centroids, the loads 5 % higher; docs/validation.md).
    assert boundary.kind == "divergence" and lam_b == pytest.approx(54505, rel=1e-3)
    auto = timing.COMPARE_PERIODS * 2 * math.pi / basis.frequencies[2]
    values = np.linspace(30000.0, 65000.0, 15)
    at_auto = _criterion_lambda_div(basis, station_loads, values, auto)
    at_15 = _criterion_lambda_div(basis, station_loads, values, 0.015)
    assert abs(at_auto / lam_b - 1.0) < AGREEMENT_TOLERANCE  # measured −1.2 %
    assert at_15 / lam_b - 1.0 < -AGREEMENT_TOLERANCE  # measured −28 %: conservative here


def test_sample_boundary_kind_with_and_without_aero_damping(sample):
    """Both are divergence: at 54.5 kN without the plunge term, 62.5 kN with it (U∞ = 272 m/s),
    where a steady climb relieves every station's incidence (docs/method.md §5)."""
    vehicle, prepared = sample
    report = run_divergence(vehicle, prepared=prepared, with_alpha_study=False)
    damped = run_divergence(vehicle, prepared=prepared, with_alpha_study=False,
                            aero_damping=True)
    assert report.boundary.kind == "divergence" and damped.boundary.kind == "divergence"
    assert report.boundary.lambda_N == pytest.approx(54505, rel=1e-3)
    assert damped.boundary.lambda_N == pytest.approx(62468, rel=1e-3)
    assert damped.flight_speed == pytest.approx(vehicle.flight.speed)
    assert report.verdict.source == damped.verdict.source == "stability_boundary"
