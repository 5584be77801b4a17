"""Monte Carlo studies along a flight: each sample runs the envelope of core.envelope on its own
vehicle (``launchdiv montecarlo --trajectory``).

The sample vehicle (config/sample_vehicle.yaml) along its ascent (config/sample_trajectory.csv),
the coarse mesh: the Mach grid's 28 node solves take about a second, once for every study here.
A q scale's closed form: λ_div does not depend on q, so a factor f on q(t) gives every point
the margin (1 + m)/f − 1 of the nominal flight, and the same minimum time.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from launchdiv_ros.cli import main
from launchdiv_ros.core.aero.mach_grid import MachLoadsTable
from launchdiv_ros.core.envelope import flight_envelope
from launchdiv_ros.core.flight.trajectory import read_trajectory
from launchdiv_ros.core.io import load_vehicle, parse_yaml_text, vehicle_from_mapping
from launchdiv_ros.core.io.yaml_vehicle import read_vehicle_text
from launchdiv_ros.core.montecarlo import OUTPUTS, StudyPlan, make_plan, summarise_study
from launchdiv_ros.study.engine import run_serial, run_study
from launchdiv_ros.study.records import replay_sample

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
FLIGHT = ROOT / "config" / "sample_trajectory.csv"


def _text_with(section: dict[str, Any] | None) -> str:
    text = read_vehicle_text(SAMPLE)
    text = text[:text.index("\nuncertainty:")] + "\n"
    if section is not None:
        text += "uncertainty: " + json.dumps(section) + "\n"  # a JSON mapping is YAML
    return text


def _vehicle_with(section: dict[str, Any]) -> Any:
    return vehicle_from_mapping(parse_yaml_text(_text_with(section)), source=str(SAMPLE))


@pytest.fixture(scope="module", autouse=True)
def _forget_one_thread_panel_solutions() -> Iterator[None]:
    """The plan solves the Mach grid on one BLAS thread; later tests compare offline solves
    made with the default thread count to 1e-15 (see test_montecarlo)."""
    yield
    from launchdiv_ros.core.aero import solver

    solver.clear_cache()


@pytest.fixture(scope="module")
def flight() -> Any:
    return read_trajectory(FLIGHT)


@pytest.fixture(scope="module")
def plan(flight: Any) -> StudyPlan:
    """The sample's own uncertainty section (structure, loads, q) along its ascent."""
    return make_plan(load_vehicle(str(SAMPLE)), 31, resolution="coarse", trajectory=flight)


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """A real LocalCluster of two worker processes, reached only through its address."""
    import distributed

    environment = dict(os.environ)
    try:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as local:
            yield local.scheduler_address
    finally:
        os.environ.clear()
        os.environ.update(environment)


def test_the_plan_shares_the_mach_grid_and_a_sample_solves_no_panel(plan: StudyPlan) -> None:
    envelope = plan.envelope
    assert envelope is not None and envelope.nodes is not None
    assert not plan.panel_solve_per_sample
    # The ascent reaches M 2.72: the subsonic grid 0 … 0.9 and the supersonic 1.2 … 2.9.
    assert sorted(envelope.nodes)[0] == 0.0 and 2.9 in envelope.nodes
    assert 9 <= len(envelope.times) <= 12
    result = run_serial(plan, 1).results[0]
    assert result.ok, result.error
    # 10 flight times (none in the transonic band: its edges are evaluated from either side)
    # and 8 refinement evaluations.
    assert result.points_computed == len(envelope.times) + envelope.refine
    assert 4.1 < result.minimum_time_s < 4.4 and 2.6 < result.minimum_mach < 2.75
    assert 0.0 < result.minimum_propellant_fraction < 0.05
    assert result.boundary_kind is not None and math.isfinite(result.lambda_div_criterion_N)


def test_envelope_samples_are_identical_serially_and_on_one_and_two_workers(
        plan: StudyPlan, cluster: str) -> None:
    environment = dict(os.environ)
    serial = run_serial(plan, 6)
    one = run_study(plan, 6, workers=1)
    two = run_study(plan, 6, scheduler=cluster, batch_size=2)
    assert (one.info.workers, two.info.workers, two.info.batches) == (1, 2, 3)
    prints = [[r.fingerprint() for r in run.results] for run in (serial, one, two)]
    assert prints[0] == prints[1] == prints[2]
    assert all(r.ok for r in serial.results)
    documents = {json.dumps(summarise_study(plan, run.results).document())
                 for run in (serial, one, two)}
    assert len(documents) == 1
    assert dict(os.environ) == environment


def test_a_q_scale_moves_every_margin_and_never_the_time_of_the_minimum(flight: Any) -> None:
    section = {"parameters": [{"field": "flight.reference_lambda",
                               "scale": {"distribution": "lognormal", "sigma": 0.1}}]}
    vehicle = _vehicle_with(section)
    plan = make_plan(vehicle, 3, resolution="coarse", trajectory=flight)
    envelope = plan.envelope
    assert envelope is not None and envelope.nodes is not None
    nominal = flight_envelope(vehicle, flight, times=envelope.times, refine=envelope.refine,
                              lambda_max=envelope.lambda_max, resolution="coarse",
                              criterion=False,
                              loads_table=MachLoadsTable(vehicle, "coarse", nodes=envelope.nodes))
    m0 = nominal.minimum.margin
    assert m0 is not None
    results = run_serial(plan, 12).results
    factors = [r.inputs[0] for r in results]
    assert max(factors) / min(factors) > 1.2  # the draws spread
    for r, f in zip(results, factors, strict=True):
        # Closed form; 1e-12: the margin is λ_div/(f·q·A) − 1 against (λ_div/(q·A) − 1), a few
        # roundings apart.
        assert (1.0 + r.margin_percent / 100.0) * f == pytest.approx(1.0 + m0, rel=1e-12)
        assert r.minimum_time_s == nominal.minimum.time_s
        assert r.reference_lambda_N == pytest.approx(f * nominal.minimum.lambda_N, rel=1e-12)


def test_a_few_flight_times_find_the_dense_envelope_s_minimum(plan: StudyPlan,
                                                               flight: Any) -> None:
    envelope = plan.envelope
    assert envelope is not None
    vehicle = plan.vehicle

    def minimum(**options: Any) -> float:
        table = MachLoadsTable(vehicle, "coarse", nodes=envelope.nodes)
        found = flight_envelope(vehicle, flight, resolution="coarse", criterion=False,
                                lambda_max=envelope.lambda_max, loads_table=table,
                                **options).minimum.margin
        assert found is not None
        return found

    few = minimum(times=envelope.times, refine=envelope.refine)
    dense = minimum(points=50, refine=8)
    # Measured 0 on the coarse mesh (1.5e-5 on the default one; the margin a fraction, about
    # 9.39): 1e-4 is 0.01 percentage points, a thousandth of the study's standard deviation of
    # the margin; with 6 refinement evaluations it is 1.5e-4 here and 1.6e-3 at the default mesh.
    assert abs(few - dense) < 1e-4


def test_loads_draws_apply_to_the_interpolated_loads_of_every_point(flight: Any) -> None:
    section = {"parameters": [{"field": "loads.cn_alpha",
                               "scale": {"distribution": "normal", "sigma": 0.05}}]}
    vehicle = _vehicle_with(section)
    plan = make_plan(vehicle, 8, resolution="coarse", trajectory=flight)
    assert plan.envelope is not None
    table = MachLoadsTable(vehicle, "coarse", nodes=plan.envelope.nodes)
    for r in run_serial(plan, 4).results:
        unscaled = table.loads_at(r.minimum_mach).total_cn_alpha
        assert r.cn_alpha_per_rad == pytest.approx(r.inputs[0] * unscaled, rel=1e-12)
        assert r.minimum_mach not in plan.envelope.nodes  # an interpolated Mach number


def test_the_command_along_a_flight_records_and_replays_a_sample(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import pandas

    out = tmp_path / "study"
    argv = ["montecarlo", str(SAMPLE), "--samples", "5", "--seed", "4", "--trajectory",
            str(FLIGHT), "--points", "10", "--refine", "5", "--resolution", "coarse",
            "--workers", "0", "--out", str(out), "--json"]
    assert main(argv) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["margin"]["over"] == "envelope minimum"
    assert document["settings"]["envelope"]["refine_evaluations"] == 5
    assert document["minimum_at"]["time_s"]["count"] == 5
    assert (out / "trajectory.csv").read_bytes() == FLIGHT.read_bytes()
    table = pandas.read_parquet(out / "samples.parquet")
    assert list(table.columns)[-len(OUTPUTS):] == list(OUTPUTS)
    assert table["minimum_time_s"].between(4.0, 4.5).all()
    assert main(["montecarlo", "--replay-sample", "3", "--out", str(out)]) == 0
    assert "reproduced bit for bit" in capsys.readouterr().out
    assert replay_sample(out, 0).identical


@pytest.mark.parametrize(("section", "extra", "message"), [
    ({"parameters": [{"field": "flight.mach", "shift": {"distribution": "normal",
                                                         "sigma": 0.02}}]}, [],
     "uncertainty.parameters[0].field = 'flight.mach': cannot be drawn along a trajectory"),
    ({"parameters": [{"field": "flight.reference_lambda",
                      "shift": {"distribution": "normal", "sigma": 10.0}}]}, [],
     "uncertainty.parameters[0].field = 'flight.reference_lambda': takes only scale along"),
    ({"parameters": [{"field": "loads.cn_alpha", "scale": {"distribution": "normal",
                                                            "sigma": 0.05}}]},
     ["--points", "1"], "--points: 1: must be in [2,"),
])
def test_a_bad_study_along_a_flight_is_one_line_exit_2_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], section: dict[str, Any],
        extra: list[str], message: str) -> None:
    config = tmp_path / "v.yaml"
    config.write_text(_text_with(section))
    out = tmp_path / "study"
    code = main(["montecarlo", str(config), "--samples", "3", "--trajectory", str(FLIGHT),
                 "--workers", "0", "--resolution", "coarse", "--out", str(out), *extra])
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and message in lines[0], captured.err
    assert captured.out == "" and not out.exists()


def test_points_without_a_trajectory_is_one_line_exit_2(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["montecarlo", str(SAMPLE), "--samples", "3", "--points", "12"]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and "--points: applies to a study along a flight" in lines[0]
