"""The flight envelope (docs/method.md §6): the point where it meets launchdiv divergence, the
margins its JSON reports, the caches, the flight times and the transonic flag."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from samples import SAMPLE, SAMPLE_TRAJECTORY

from launchdiv_ros.cli import main
from launchdiv_ros.core.aero.mach_grid import MachLoadsTable, method_nodes
from launchdiv_ros.core.aero.methods import SUBSONIC_PANEL
from launchdiv_ros.core.envelope import (
    Envelope,
    flight_envelope,
    fraction_source,
    vehicle_at,
)
from launchdiv_ros.core.errors import UnsupportedError
from launchdiv_ros.core.flight.flight_times import flight_times
from launchdiv_ros.core.flight.trajectory import (
    Trajectory,
    read_trajectory,
    trajectory_csv_text,
)
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.modal import modal_basis

# A short boost-and-coast on the sample: full at t = 1 s (M = 0.8, a node of the Mach grid),
# burning to t = 3 s, then coasting through the transonic band and back.
ROWS = ((0.0, 0.0, 0.0, 0.0, 1.0), (1.0, 100.0, 0.8, 45000.0, 1.0),
        (2.0, 400.0, 0.88, 50000.0, 0.5), (3.0, 900.0, 1.1, 70000.0, 0.0),
        (5.0, 2000.0, 0.95, 40000.0, 0.0), (8.0, 3500.0, 0.6, 15000.0, 0.0),
        (10.0, 4500.0, 0.4, 6000.0, 0.0))


def _trajectory() -> Trajectory:
    t, alt, mach, q, f = (np.array(c) for c in zip(*ROWS, strict=True))
    return Trajectory(time=t, altitude=alt, mach=mach, dynamic_pressure=q,
                      propellant_fraction=f, source="short.csv")


@pytest.fixture(scope="module")
def sample():
    return load_vehicle(str(SAMPLE))


@pytest.fixture(scope="module")
def short_envelope(sample) -> Envelope:
    return flight_envelope(sample, _trajectory(), 12, resolution="coarse", mach_step=0.3)


def _cli(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_envelope_at_one_full_time_equals_launchdiv_divergence(sample, capsys, tmp_path):
    """At t = 1 s the vehicle is full and at M = 0.8: the envelope's two λ_div and margins are
    those of launchdiv divergence on the vehicle file at M = 0.8 and λ_ref = q·A_ref."""
    trajectory = _trajectory()
    envelope = flight_envelope(sample, trajectory, times=[1.0], resolution="coarse",
                               refine=0)
    (point,) = envelope.points
    assert point.propellant_fraction == 1.0 and point.mach == 0.8
    lam = 45000.0 * sample.reference.area
    assert point.lambda_N == pytest.approx(lam, rel=1e-15)
    root = point.result.lambda_criterion_N
    text = SAMPLE.read_text().replace("mach: 0.9", "mach: 0.8").replace(
        "reference_lambda: 1757.8", f"reference_lambda: {lam!r}")
    config = tmp_path / "at_mach_0.8.yaml"
    config.write_text(text)
    # a sweep bracketing the envelope's λ_div tightly: its linear interpolation is the root
    code, out, err = _cli(capsys, "divergence", str(config), "--resolution", "coarse", "--json",
                          "--lambda", f"{root * (1 - 1e-7)!r},{root * (1 + 1e-7)!r}")
    assert code == 0, err
    document = json.loads(out)
    assert [run["state"] for run in document["runs"]] == ["stable", "unstable"]
    assert document["lambda_div_N"] == pytest.approx(root, rel=1e-9)
    boundary = document["stability_boundary"]
    assert boundary["lambda_N"] == pytest.approx(point.result.lambda_boundary_N, rel=1e-12)
    assert document["verdict"]["source"] == "stability_boundary"
    assert document["verdict"]["margin_percent"] / 100.0 == pytest.approx(point.margin_boundary,
                                                                         rel=1e-9)
    assert document["margin_percent"] / 100.0 == pytest.approx(point.margin_criterion, rel=1e-6)
    assert document["compare_time_s"] == point.result.compare_time_s
    # and divergence --trajectory --time at the same instant is the same state
    csv = tmp_path / "short.csv"
    csv.write_text(trajectory_csv_text(trajectory))
    code, out, err = _cli(capsys, "divergence", str(SAMPLE), "--trajectory", str(csv),
                          "--time", "1.0", "--resolution", "coarse", "--json")
    assert code == 0, err
    at_time = json.loads(out)
    assert at_time["stability_boundary"]["lambda_N"] == pytest.approx(boundary["lambda_N"],
                                                                      rel=1e-12)
    assert at_time["reference_lambda_N"] == pytest.approx(lam, rel=1e-15)
    assert at_time["flight_condition"]["propellant_fraction"] == 1.0
    assert at_time["lambda_div_N"] == pytest.approx(root, rel=1e-3)  # a 4 % bracket, linear


def test_burnt_out_modes_equal_a_file_written_with_the_burnt_out_masses(sample, tmp_path):
    from launchdiv_ros.core.io import parse_yaml_text, vehicle_from_mapping

    s = sample.structure
    data = parse_yaml_text(SAMPLE.read_text())
    stations = data["structure"]["stations"]
    stations["mass"] = [float(m - p) for m, p in zip(s.mass, s.propellant_mass, strict=True)]
    stations["rotary_inertia"] = [float(j - p) for j, p in
                                  zip(s.rotary_inertia, s.propellant_rotary_inertia,
                                      strict=True)]
    del stations["propellant_mass"], stations["propellant_rotary_inertia"]
    del data["propulsion"], data["uncertainty"]  # the section draws the propellant too
    written = vehicle_from_mapping(data)
    assert not written.structure.has_propellant
    burnt = modal_basis(s.burnt_out, count=sample.analysis.modes)
    dry = modal_basis(written.structure, count=sample.analysis.modes)
    np.testing.assert_allclose(burnt.frequencies, dry.frequencies, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(burnt.deflection, dry.deflection, rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(burnt.slope, dry.slope, rtol=0.0, atol=1e-10)
    # the envelope's burnt-out state is the same basis, and the compare time follows it
    envelope = flight_envelope(sample, _trajectory(), times=[8.0], resolution="coarse",
                               mach_step=0.3, refine=0)
    state = envelope.solver.modes(0.0)
    np.testing.assert_allclose(state.basis.frequencies, dry.frequencies, rtol=1e-12)
    assert state.compare_time == pytest.approx(written.analysis.compare_time, rel=1e-12)
    assert written.analysis.compare_time < sample.analysis.compare_time  # lighter, stiffer
    assert envelope.points[0].result.compare_time_s == state.compare_time


def test_margins_in_the_json_are_lambda_div_over_lambda_minus_one(capsys, tmp_path):
    plot = tmp_path / "envelope.png"
    code, out, err = _cli(capsys, "envelope", str(SAMPLE), "--trajectory",
                          str(SAMPLE_TRAJECTORY), "--points", "10", "--resolution", "coarse",
                          "--mach-step", "0.3", "--json", "--plot", str(plot))
    assert code == 0, err
    assert plot.stat().st_size > 10_000
    document = json.loads(out)
    area = document["reference_area_m2"]
    points = document["points"]
    assert len(points) >= 10
    keys = {"time_s", "mach", "dynamic_pressure_pa", "lambda_N", "lambda_boundary_N",
            "lambda_div_criterion_N", "margin_boundary", "margin_criterion", "transonic"}
    assert all(keys <= set(p) for p in points)
    computed = [p for p in points if not p["transonic"]]
    skipped = [p for p in points if p["transonic"]]
    # The sample goes supersonic: points beyond the transonic band are computed; a point inside
    # it (the sample crosses it in half a second, so ten points may miss it) is flagged.
    assert any(p["mach"] >= 1.2 for p in computed) and any(p["mach"] <= 0.9 for p in computed)
    for p in points:
        assert p["lambda_N"] == pytest.approx(p["dynamic_pressure_pa"] * area, rel=1e-14)
    for p in computed:
        for key, div in (("margin_boundary", "lambda_boundary_N"),
                         ("margin_criterion", "lambda_div_criterion_N")):
            assert p[key] == pytest.approx(p[div] / p["lambda_N"] - 1.0, rel=1e-12)
        assert not 0.9 < p["mach"] < 1.2
    for p in skipped:
        assert 0.9 < p["mach"] < 1.2
        assert p["margin_boundary"] is None and p["margin_criterion"] is None
        assert p["lambda_boundary_N"] is None and p["lambda_div_criterion_N"] is None
        assert "not supported" in p["not_computed"]
    minimum = document["minimum"]
    assert minimum["basis"] == "stability_boundary"
    assert minimum["margin"] == min(p["margin_boundary"] for p in computed)
    best = next(p for p in points if p["margin_boundary"] == minimum["margin"])
    assert (minimum["time_s"], minimum["mach"]) == (best["time_s"], best["mach"])
    # the sample is closest to divergence supersonic, near maximum q, far from the band
    assert minimum["mach"] > 2.0 and minimum["borders_not_computed"] is False
    assert document["not_computed"]["count"] == len(skipped)


def test_caches_solve_each_mach_node_and_each_propellant_state_once(short_envelope) -> None:
    env = short_envelope
    assert all(count == 1 for count in env.aero_solves.values())
    assert all(count == 1 for count in env.mode_solves.values())
    nodes = set(method_nodes(SUBSONIC_PANEL, 0.3))
    assert set(env.aero_solves) <= nodes
    computed = [p for p in env.points if not p.transonic]
    fractions = {round(p.propellant_fraction, 12) for p in computed}
    assert set(env.mode_solves) == fractions
    coasting = [p for p in computed if p.propellant_fraction == 0.0]
    assert len(coasting) >= 2  # every coasting point shares the burnt-out modes
    # looking a computed point up again solves nothing new
    before = (dict(env.aero_solves), dict(env.mode_solves))
    again = env.lambda_div_at(computed[1].time_s)
    assert again.result is computed[1].result or again.result == computed[1].result
    assert (dict(env.aero_solves), dict(env.mode_solves)) == before


def test_lambda_div_at_a_condition_and_in_the_band(short_envelope) -> None:
    env = short_envelope
    point = env.lambda_div_at(mach=0.6, dynamic_pressure=20000.0, propellant_fraction=0.0)
    assert not point.transonic and point.time_s is None
    assert point.lambda_N == pytest.approx(20000.0 * env.vehicle.reference.area)
    assert point.margin_boundary == pytest.approx(
        point.result.lambda_boundary_N / point.lambda_N - 1.0)
    band = env.lambda_div_at(mach=1.05, dynamic_pressure=60000.0, propellant_fraction=0.0)
    assert band.transonic and band.margin_boundary is None
    assert band.result.lambda_boundary_N is None and band.result.lambda_criterion_N is None


def test_flight_times_hold_max_q_burnout_and_the_method_edges() -> None:
    trajectory = read_trajectory(SAMPLE_TRAJECTORY)
    vehicle = load_vehicle(str(SAMPLE))
    fractions = fraction_source(vehicle, trajectory).at_rows
    chosen = flight_times(trajectory, fractions, 30, [0.9])
    times = [c.time_s for c in chosen]
    reasons = " ".join(c.reason for c in chosen)
    assert times == sorted(times)
    t_max_q = float(trajectory.time[int(np.argmax(trajectory.dynamic_pressure))])
    t_burnout = float(trajectory.time[np.flatnonzero(fractions <= 0.0)[0]])
    assert t_max_q in times and t_burnout in times
    for word in ("maximum q", "burn-out", "maximum Mach", "M = 0.9", "last sample"):
        assert word in reasons
    crossings = [c.time_s for c in chosen if "M = 0.9" in c.reason]
    assert len(crossings) == 2  # up through the band and down again
    for t in crossings:
        assert float(np.interp(t, trajectory.time, trajectory.mach)) == pytest.approx(0.9)
    assert 28 <= len(chosen) <= 32
    q_first = float(np.interp(times[0], trajectory.time, trajectory.dynamic_pressure))
    assert q_first >= 1e-3 * float(np.max(trajectory.dynamic_pressure))


def test_mach_grid_nodes_are_exact_and_interpolation_is_close(sample) -> None:
    table = MachLoadsTable(sample, "coarse", 0.1)
    from launchdiv_ros.core.aero import station_loads

    direct = station_loads(sample, mach=0.75, resolution="coarse")
    between = table.loads_at(0.75)
    assert set(table.solve_counts) == {0.6, 0.7, 0.8, 0.9}
    # the coarse mesh's slopes are the least smooth in Mach (bench_envelope.py: 0.07 % at the
    # default mesh)
    np.testing.assert_allclose(between.cn_alpha, direct.cn_alpha, rtol=0,
                               atol=5e-3 * np.max(np.abs(direct.cn_alpha)))
    assert between.total_cn_alpha == pytest.approx(direct.total_cn_alpha, rel=3e-3)
    node = table.loads_at(0.8)
    exact = station_loads(sample, mach=0.8, resolution="coarse")
    np.testing.assert_array_equal(node.cn_alpha, exact.cn_alpha)
    assert all(count == 1 for count in table.solve_counts.values())
    with pytest.raises(UnsupportedError, match="not supported"):
        table.loads_at(1.0)
    assert MachLoadsTable.method_at(1.0) is None


def test_vehicle_at_a_time_is_the_vehicle_as_it_flies(sample) -> None:
    trajectory = _trajectory()
    fraction = float(np.interp(2.0, trajectory.time, trajectory.propellant_fraction))
    condition = trajectory.condition(2.0, propellant_fraction=fraction)
    state = vehicle_at(sample, condition)
    assert state.flight.mach == pytest.approx(0.88)
    assert state.flight.reference_lambda == pytest.approx(50000.0 * sample.reference.area)
    burnt = 0.5 * sample.structure.propellant_total
    assert state.structure.total_mass == pytest.approx(sample.structure.total_mass - burnt)
    assert state.analysis.compare_time < sample.analysis.compare_time


def test_a_burning_vehicle_needs_a_fraction_source(sample, tmp_path, capsys) -> None:
    rows = "time_s,altitude_m,mach,dynamic_pressure_pa\n0,0,0,0\n1,100,0.5,20000\n"
    csv = tmp_path / "no_fraction.csv"
    csv.write_text(rows)
    # the sample's propulsion schedule stands in for the missing column
    code, out, err = _cli(capsys, "envelope", str(SAMPLE), "--trajectory", str(csv),
                          "--points", "3", "--resolution", "coarse", "--mach-step", "0.5",
                          "--json")
    assert code == 0, err
    document = json.loads(out)
    assert document["propellant_fraction_source"].startswith("the vehicle file's schedule")
    last = document["points"][-1]
    expected = float(sample.propulsion.propellant_fraction(last["time_s"]))
    assert last["propellant_fraction"] == pytest.approx(expected)
    text = SAMPLE.read_text()
    head, tail = text.split("propulsion:", 1)
    without = head + "flight:" + tail.split("\nflight:", 1)[1]
    config = tmp_path / "no_propulsion.yaml"
    config.write_text(without)
    code, out, err = _cli(capsys, "envelope", str(config), "--trajectory", str(csv),
                          "--points", "3", "--resolution", "coarse")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "propulsion" in err and "propellant_fraction" in err


def test_envelope_margin_threshold_reports_the_first_crossing(sample) -> None:
    envelope = flight_envelope(sample, _trajectory(), 8, resolution="coarse", mach_step=0.3,
                               threshold=200.0, refine=0)
    crossing = envelope.threshold
    computed = [p for p in envelope.points if p.margin_boundary is not None]
    first = next(p for p in computed if p.margin_boundary < 200.0)
    assert (crossing.time_s, crossing.margin) == (first.time_s, first.margin_boundary)
    before = [p for p in computed if p.time_s < first.time_s]
    assert crossing.after_s == (before[-1].time_s if before else None)
    never = flight_envelope(sample, _trajectory(), 8, resolution="coarse", mach_step=0.3,
                            threshold=-0.5, refine=0)
    assert never.threshold.time_s is None


def test_the_minimum_is_refined_between_its_neighbours(sample) -> None:
    """A flight whose λ peaks at a subsonic time: the golden-section evaluations land between
    the neighbours of the smallest margin and never raise it."""
    t = np.linspace(0.0, 10.0, 41)
    mach = 0.2 + 0.6 * np.sin(np.pi * t / 10.0)
    q = 50000.0 * np.sin(np.pi * t / 10.0) ** 2 + 100.0
    trajectory = Trajectory(time=t, altitude=100.0 * t, mach=mach, dynamic_pressure=q,
                            propellant_fraction=np.clip(1.0 - t / 4.0, 0.0, 1.0))
    coarse = flight_envelope(sample, trajectory, 7, resolution="coarse", mach_step=0.3,
                             refine=0)
    refined = flight_envelope(sample, trajectory, 7, resolution="coarse", mach_step=0.3,
                              refine=6)
    added = [p for p in refined.points if p.refinement]
    assert len(added) == 6
    assert refined.minimum.margin <= coarse.minimum.margin
    assert all(math.isfinite(p.margin_boundary) for p in added)


def test_aerodynamic_damping_at_a_time_equals_divergence_with_damping(sample) -> None:
    """With the plunge term the speed comes from the trajectory (or the standard atmosphere):
    the envelope's boundary at a time is run_divergence's on the vehicle at that time."""
    from launchdiv_ros.core.pipeline import Prepared, run_divergence

    t = np.array([0.0, 1.0, 2.0])
    trajectory = Trajectory(time=t, altitude=[0.0, 300.0, 900.0], mach=[0.0, 0.6, 0.8],
                            dynamic_pressure=[0.0, 25000.0, 40000.0],
                            propellant_fraction=[1.0, 0.7, 0.4], speed=[0.0, 204.0, 271.0])
    envelope = flight_envelope(sample, trajectory, times=[1.0], resolution="coarse",
                               mach_step=0.3, aero_damping=True, refine=0)
    (point,) = envelope.points
    assert point.result.flight_speed_m_s == pytest.approx(204.0)
    condition = envelope.condition(1.0)
    state = vehicle_at(sample, condition)
    assert state.flight.speed == pytest.approx(204.0, rel=1e-12)
    modes = envelope.solver.modes(condition.propellant_fraction)
    loads = envelope.solver.loads.loads_at(0.6)
    report = run_divergence(state, [1e5], prepared=Prepared(loads=loads, basis=modes.basis),
                            aero_damping=True, with_alpha_study=False)
    assert report.flight_speed == pytest.approx(204.0, rel=1e-12)
    # the same search limit gives the same boundary to its bisection tolerance
    again = envelope.solver.lambda_div(0.6, condition.propellant_fraction, report.flight_speed)
    assert again.lambda_boundary_N == pytest.approx(point.result.lambda_boundary_N, rel=1e-9)
    from launchdiv_ros.core.stability import stability_boundary

    direct = stability_boundary(modes.basis, loads, envelope.solver.lambda_max,
                                flight_speed=report.flight_speed)
    assert direct.lambda_N == pytest.approx(point.result.lambda_boundary_N, rel=1e-9)
    undamped = flight_envelope(sample, trajectory, times=[1.0], resolution="coarse",
                               mach_step=0.3, refine=0).points[0]
    assert undamped.result.flight_speed_m_s is None
    assert undamped.result.lambda_boundary_N != point.result.lambda_boundary_N
