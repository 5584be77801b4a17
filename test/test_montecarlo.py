"""Monte Carlo studies: one sample (core.montecarlo), the Dask engine (study.engine), the result
files and the replay (study.records), and ``launchdiv montecarlo``.

The closed form: every EI times one factor s scales Ω² by s and leaves the mass-normalised
shapes, and so A, unchanged; det(sΩ² + λA) = 0 is det(Ω² + (λ/s)A) = 0, so the exact boundary
is λ_b(s) = s·λ_b(1) (divergence and flutter alike). Measured on the sample vehicle for
s = 0.7 … 1.4: |λ_b(s)/(s·λ_b(1)) − 1| ≤ 3.5e-15. A normal s ~ N(1, σ) therefore gives a normal
boundary N(λ_b(1), (σ·λ_b(1))²) and a normal margin of standard deviation 100·σ·λ_b(1)/λ_ref %.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.special

from launchdiv_ros.cli import main
from launchdiv_ros.core.io import load_vehicle, parse_yaml_text, vehicle_from_mapping
from launchdiv_ros.core.io.yaml_vehicle import read_vehicle_text
from launchdiv_ros.core.montecarlo import (
    OUTPUTS,
    StudyPlan,
    analyse_sample,
    make_plan,
    summarise_study,
)
from launchdiv_ros.study import engine
from launchdiv_ros.study.engine import run_serial, run_study
from launchdiv_ros.study.records import replay_sample

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"  # the numbers below are its
SIGMA = 0.05


def _vehicle_with(section: dict[str, Any]) -> Any:
    data = parse_yaml_text(read_vehicle_text(SAMPLE))
    assert isinstance(data, dict)
    data["uncertainty"] = section
    return vehicle_from_mapping(data, source=str(SAMPLE))


def _write_vehicle(path: Path, section: dict[str, Any] | None) -> Path:
    text = read_vehicle_text(SAMPLE)
    text = text[:text.index("\nuncertainty:")] + "\n"
    if section is not None:
        text += "uncertainty: " + json.dumps(section) + "\n"  # a JSON mapping is YAML
    path.write_text(text)
    return path


EI_ONLY = {"parameters": [{"field": "structure.flexural_rigidity",
                           "scale": {"distribution": "normal", "sigma": SIGMA}}]}


@pytest.fixture(scope="module", autouse=True)
def _forget_one_thread_panel_solutions() -> Iterator[None]:
    """A study solves its shared panel loads on one BLAS thread (the same bits on any worker);
    the panel solver's cache would hand those solutions, a few ulps from the default thread
    count's, to later tests that compare offline results with a graph's to 1e-15."""
    yield
    from launchdiv_ros.core.aero import solver

    solver.clear_cache()


@pytest.fixture(scope="module")
def sample_plan() -> StudyPlan:
    """The sample vehicle's own uncertainty section (structure, loads, flight), coarse mesh."""
    return make_plan(load_vehicle(str(SAMPLE)), 20240611, resolution="coarse")


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """A real LocalCluster of two worker processes, reached only through its address."""
    import os

    import distributed

    # it stands for a cluster started elsewhere: what its nanny writes into this process's
    # environment (OMP_NUM_THREADS=1, ...) must not reach the graphs later tests start
    environment = dict(os.environ)
    try:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as local:
            yield local.scheduler_address
    finally:
        os.environ.clear()
        os.environ.update(environment)


def _fingerprints(results: Any) -> list[bytes]:
    return [r.fingerprint() for r in results]


def test_the_boundary_scales_with_one_ei_factor_and_its_statistics_are_normal() -> None:
    count = 160
    plan = make_plan(_vehicle_with(EI_ONLY), 7, resolution="coarse")
    nominal = analyse_sample(make_plan(_vehicle_with(
        {"parameters": [{"field": "structure.flexural_rigidity",
                         "scale": {"distribution": "uniform", "low": 1.0, "high": 1.0 + 1e-15}}]}),
        0, resolution="coarse"), 0)
    lam0 = nominal.lambda_boundary_N
    assert nominal.boundary_kind == "divergence" and 4e4 < lam0 < 7e4
    results = run_serial(plan, count).results
    s = np.array([r.inputs[0] for r in results])
    lam = np.array([r.lambda_boundary_N for r in results])
    assert all(r.boundary_kind == "divergence" for r in results)
    # The law, sample by sample.
    assert np.max(np.abs(lam / (s * lam0) - 1.0)) < 1e-9
    summary = summarise_study(plan, results, threshold_percent=None)
    ref = plan.vehicle.flight.reference_lambda
    # Predicted: mean λ0, σ = SIGMA·λ0. Each within three standard errors of its estimate for
    # N = 160: the mean to 3σ/√N (0.24 σ), the standard deviation to 3/√(2(N − 1)) (17 %).
    sigma = SIGMA * lam0
    tolerance = 3.0 / math.sqrt(2 * (count - 1))
    assert abs(summary.lambda_boundary.mean - lam0) < 3.0 * sigma / math.sqrt(count)
    assert summary.lambda_boundary.std == pytest.approx(sigma, rel=tolerance)
    margin_sigma = 100.0 * sigma / ref
    assert summary.margin.std == pytest.approx(margin_sigma, rel=tolerance)
    # A normal margin: its 5th percentile near mean − 1.645σ, and P(margin below mean − σ)
    # inside its interval around Φ(−1) = 0.159.
    centre = 100.0 * (lam0 - ref) / ref
    assert summary.margin.p05 == pytest.approx(centre - 1.645 * margin_sigma,
                                               abs=0.6 * margin_sigma)
    below = summarise_study(plan, results, threshold_percent=centre - margin_sigma).below_threshold
    assert below is not None
    assert below.ci_low <= scipy.special.ndtr(-1.0) <= below.ci_high
    assert summary.sensitivity == (("structure.flexural_rigidity", pytest.approx(1.0)),)


def test_seeded_results_are_identical_in_this_process_and_on_a_cluster(
        sample_plan: StudyPlan, cluster: str) -> None:
    serial = run_serial(sample_plan, 20)  # batches of 3 (samples/(8 × 1 worker))
    remote = run_study(sample_plan, 20, scheduler=cluster, batch_size=6)
    assert remote.info.workers == 2 and remote.info.batches == 4
    assert serial.info.batch_size == 3
    assert _fingerprints(serial.results) == _fingerprints(remote.results)
    documents = [json.dumps(summarise_study(sample_plan, run.results,
                                            threshold_percent=5000.0).document())
                 for run in (serial, remote)]
    assert documents[0] == documents[1]


@pytest.mark.slow
def test_the_embedded_cluster_of_one_and_of_two_workers_gives_the_same_results(
        sample_plan: StudyPlan) -> None:
    import os

    environment = dict(os.environ)
    serial = run_serial(sample_plan, 24)
    one = run_study(sample_plan, 24, workers=1)
    two = run_study(sample_plan, 24, workers=2, batch_size=3)
    assert (one.info.engine, one.info.workers, two.info.workers) == ("local cluster", 1, 2)
    assert _fingerprints(serial.results) == _fingerprints(one.results) == \
        _fingerprints(two.results)
    # distributed's nanny writes OMP_NUM_THREADS=1 and the like into this process's
    # environment: processes started later (a graph's nodes) must not inherit them
    assert dict(os.environ) == environment


def test_geometry_samples_solve_their_panels_identically_everywhere(cluster: str) -> None:
    # Every sample solves its own panel mesh: the LU is big enough for a threaded BLAS, and this
    # process may have several threads where a worker has one. Each sample runs with one.
    section = {"parameters": [
        {"field": "geometry.fins.span", "scale": {"distribution": "uniform", "low": 0.9,
                                                  "high": 1.1}},
        {"field": "flight.mach", "shift": {"distribution": "normal", "sigma": 0.02,
                                           "high": 0.08}}]}
    plan = make_plan(_vehicle_with(section), 5, resolution="coarse")
    assert plan.panel_solve_per_sample and plan.loads is None
    here = run_serial(plan, 3)
    there = run_study(plan, 3, scheduler=cluster)
    assert there.info.batch_size == 1
    assert _fingerprints(here.results) == _fingerprints(there.results)
    spans = {r.cn_alpha_per_rad for r in here.results}
    assert len(spans) == 3 and all(r.ok for r in here.results)


def test_the_command_records_every_sample_and_replays_one_bit_for_bit(
        tmp_path: Path, cluster: str, capsys: pytest.CaptureFixture[str]) -> None:
    import pandas

    out = tmp_path / "study"
    argv = ["montecarlo", str(SAMPLE), "--samples", "16", "--seed", "9", "--resolution",
            "coarse", "--scheduler", cluster, "--out", str(out), "--json", "--threshold",
            "5000"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    document = json.loads(captured.out)
    assert "samples/s" in captured.err and "samples/s" not in captured.out
    for key in ("samples", "seed", "lambda_boundary_N", "lambda_div_criterion_N", "margin",
                "probability_margin_below_zero", "sensitivity"):
        assert key in document
    for key in ("mean", "std", "p01", "p05", "p50", "p95"):
        assert key in document["lambda_boundary_N"] and key in document["lambda_div_criterion_N"]
        assert key in document["margin"]
    assert document["margin"]["basis"] == "stability_boundary"
    assert set(document["probability_margin_below_zero"]) >= {"estimate", "ci_low", "ci_high"}
    assert all(set(item) >= {"field", "index"} for item in document["sensitivity"])
    assert (document["samples"], document["seed"]) == (16, 9)
    assert json.loads((out / "summary.json").read_text()) == document
    assert (out / "vehicle.yaml").read_bytes() == SAMPLE.read_bytes()
    table = pandas.read_parquet(out / "samples.parquet")
    names = [item["name"] for item in document["inputs"]]
    assert list(table.columns) == ["sample", "status", "error", *names, *OUTPUTS]
    assert list(table["sample"]) == list(range(16)) and set(table["status"]) == {"ok"}
    assert table["margin_percent"].mean() == pytest.approx(document["margin"]["mean"], rel=1e-12)

    assert main(["montecarlo", "--replay-sample", "11", "--out", str(out)]) == 0
    assert "reproduced bit for bit" in capsys.readouterr().out
    replay = replay_sample(out, 4)
    assert replay.identical and replay.recorded["motor_case_EI"] == replay.recomputed.inputs[0]

    # A table whose value was changed is caught, by its bits.
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = out / "samples.parquet"
    stored = pq.read_table(path)
    column = stored.column("lambda_boundary_N").to_pylist()
    column[4] = math.nextafter(column[4], math.inf)
    index = stored.column_names.index("lambda_boundary_N")
    pq.write_table(stored.set_column(index, "lambda_boundary_N", pa.array(column)), path)
    assert main(["montecarlo", "--replay-sample", "4", "--out", str(out)]) == 1
    assert "lambda_boundary_N" in capsys.readouterr().out


def test_a_failed_sample_is_listed_with_its_inputs_and_the_study_exits_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A shift of σ = 2 kg on a 3.2 kg station: about 5 % of the draws make a negative mass.
    section = {"parameters": [{"field": "structure.stations.mass", "elements": [0],
                               "shift": {"distribution": "normal", "sigma": 2.0}}]}
    config = _write_vehicle(tmp_path / "v.yaml", section)
    out = tmp_path / "study"
    code = main(["montecarlo", str(config), "--samples", "60", "--workers", "0", "--resolution",
                 "coarse", "--json", "--out", str(out), "--plot", str(tmp_path / "mc.png")])
    captured = capsys.readouterr()
    assert code == 1
    document = json.loads(captured.out)
    failed = document["failed"]
    assert failed["count"] >= 1 and len(failed["samples"]) == failed["count"]
    assert document["completed"] == 60 - failed["count"]
    for item in failed["samples"]:
        assert item["inputs"]["structure.stations.mass[0]"] < -3.2
        assert "structure.stations.mass[0]" in item["error"] and "must be > 0" in item["error"]
    lines = [line for line in captured.err.splitlines() if "samples failed" in line]
    assert len(lines) == 1 and f"{failed['count']} of 60" in lines[0]
    import pandas

    table = pandas.read_parquet(out / "samples.parquet")
    assert (table["status"] == "failed").sum() == failed["count"]
    assert (tmp_path / "mc.png").stat().st_size > 10_000


@pytest.mark.parametrize(("section", "field"), [
    ({"parameters": [{"field": "structure.flexural_rigidity",
                      "scale": {"distribution": "normal", "sigma": -0.05}}]},
     "uncertainty.parameters[0].scale.sigma = -0.05: must be > 0"),
    ({"parameters": [{"field": "structure.stations.mass",
                      "scale": {"distribution": "triangular", "low": 0.9, "high": 1.1}}]},
     "uncertainty.parameters[0].scale.distribution"),
    (None, "has no uncertainty section"),
])
def test_a_bad_study_is_one_line_exit_2_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], section: Any, field: str) -> None:
    config = _write_vehicle(tmp_path / "v.yaml", section)
    out = tmp_path / "study"
    code = main(["montecarlo", str(config), "--samples", "5", "--workers", "0", "--out",
                 str(out)])
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and field in lines[0], captured.err
    assert captured.out == "" and not out.exists()


@pytest.mark.parametrize(("argv", "message"), [
    (["--samples", "0"], "must be in [1,"),
    (["--samples", "10", "--seed", "-1"], "must be in [0,"),
    (["--samples", "10", "--scheduler", "localhost"], "must be a Dask scheduler address"),
    (["--samples", "10", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"],
     "--workers sizes the local cluster"),
    (["--samples", "10", "--threshold", "nan"], "must be a finite margin"),
    ([], "--samples N is required"),
])
def test_bad_options_are_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str],
                                         message: str) -> None:
    assert main(["montecarlo", str(SAMPLE), *argv]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], lines


def test_an_unreachable_scheduler_is_one_line_exit_2(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 1.0)
    code = main(["montecarlo", str(SAMPLE), "--samples", "4", "--resolution", "coarse",
                 "--scheduler", "tcp://127.0.0.1:9"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and "cannot reach the Dask scheduler" in lines[-1]


def test_the_summary_document_is_json_and_independent_of_the_engine(
        sample_plan: StudyPlan) -> None:
    results = run_serial(sample_plan, 12).results
    summary = summarise_study(sample_plan, results[::-1], threshold_percent=None)
    document = summary.document()
    assert json.loads(json.dumps(document, allow_nan=False)) == document
    assert document["probability_margin_below_threshold"] is None
    assert summary == summarise_study(sample_plan, results, threshold_percent=None)
    assert "timing" not in document and "workers" not in json.dumps(document["settings"])


def test_the_largest_seed_is_accepted_and_a_lost_batch_keeps_its_inputs(
        sample_plan: StudyPlan) -> None:
    from launchdiv_ros.core import limits
    from launchdiv_ros.core.montecarlo import lost_sample
    from launchdiv_ros.core.uncertainty import check_seed

    assert check_seed(limits.MAX_SEED) == 2**63 - 1
    lost = lost_sample(sample_plan, 5, "the worker running samples 0…9 was lost: KilledWorker")
    ran = analyse_sample(sample_plan, 5)
    assert lost.status == "failed" and lost.inputs == ran.inputs
    assert "KilledWorker" in (lost.error or "")
