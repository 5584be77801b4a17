"""``launchdiv export``: a bag's histories, verdicts and sweeps as tidy tables.

- The synthetic sweep of bag_support: every sample a row with the recorded values, the
  verdicts and the sweep as the monitor recorded them, Parquet and CSV read by pandas in one
  line; ``launchdiv analyze`` still agrees on the same bag.
- The slope: rebuilt from the recorded modal basis on a bag written from the core's own gust
  response with the aerodynamic damping on (where α0 − α is not ψ), equal to the response's ψ;
  left out, with the reason, when the bag has no basis.
- Without pyarrow, ``--format parquet`` says what to install, in one line, exit 2, nothing
  written.
- A bag recorded by ``launchdiv run`` (ROS, slow): the verdicts equal the run's JSON and the
  slope equals α0 − α (no damping).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_support import SyntheticSweep, write_synthetic_sweep

from launchdiv_ros.bag import BagWriter, QosProfile
from launchdiv_ros.bag.tables import SAMPLE_COLUMNS, SWEEP_COLUMNS, VERDICT_COLUMNS, bag_tables
from launchdiv_ros.cli import main
from launchdiv_ros.interfaces import messages, topics

pd = pytest.importorskip("pandas")
ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
SWEEP = SyntheticSweep()


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic_sweep(tmp_path_factory.mktemp("export") / "bag", SWEEP)


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_synthetic_sweep_exports_every_sample_verdict_and_sweep(synthetic, tmp_path, fmt,
                                                                capsys) -> None:
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    out = tmp_path / "tables"
    assert main(["export", str(synthetic), "--format", fmt, "--out", str(out)]) == 0
    read = pd.read_parquet if fmt == "parquet" else pd.read_csv
    samples = read(out / f"samples.{fmt}")
    # no modal basis in this bag: the slope is left out, and the manifest says why
    assert list(samples.columns) == [c for c in SAMPLE_COLUMNS if c != "slope_rad"]
    steps = round(SWEEP.end_time_s / SWEEP.time_step_s) + 1
    assert len(samples) == len(SWEEP.lambdas) * steps * SWEEP.stations
    for index, lam in enumerate(SWEEP.lambdas):
        run = samples[samples.run_id == f"run-{index:02d}"]
        assert (run.lambda_N == lam).all() and (run.sweep_id == SWEEP.sweep_id).all()
        t, alpha = SWEEP.history(lam)
        table = run.pivot(index="time_s", columns="station", values="local_incidence_rad")
        assert np.array_equal(table.index.to_numpy(), t)  # t = i·Δt exactly
        assert np.array_equal(table.to_numpy(), alpha)  # the recorded doubles, bit for bit
    verdicts = read(out / f"verdicts.{fmt}")
    assert list(verdicts.columns) == list(VERDICT_COLUMNS)
    assert list(verdicts.lambda_N) == list(SWEEP.lambdas)
    for lam, delta in zip(verdicts.lambda_N, verdicts.delta_phi_rad, strict=True):
        assert delta == pytest.approx(SWEEP.expected_delta_phi(lam), abs=1e-15)
    assert list(verdicts.state) == ["stable", "stable", "unstable", "unstable"]
    sweeps = read(out / f"sweeps.{fmt}")
    assert list(sweeps.columns) == list(SWEEP_COLUMNS)
    assert sweeps.lambda_div_N[0] == pytest.approx(SWEEP.lambda0, rel=1e-12)
    assert bool(sweeps.bracketed[0]) and sweeps.state[0] == "complete"
    manifest = json.loads((out / "export.json").read_text())
    assert manifest["tables"]["samples"]["columns"]["time_s"]["unit"] == "s"
    assert any(n.startswith("slope_rad: left out, the bag holds no modal basis")
               for n in manifest["notes"])
    capsys.readouterr()
    assert main(["export", str(synthetic), "--format", fmt, "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rows"] == {"samples": len(samples), "verdicts": 4, "sweeps": 1}
    assert main(["analyze", str(synthetic)]) == 0  # analyze works on the same bag


def _modal_bag(out: Path) -> tuple[Path, object]:
    """A bag of one gust response of the sample vehicle with the aerodynamic damping on, as
    the graph records it: the basis, the structure, the run info and every sample."""
    from rclpy.serialization import serialize_message

    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.pipeline import prepare, run_response

    vehicle = load_vehicle(str(SAMPLE))
    ready = prepare(vehicle, "coarse")
    response = run_response(vehicle, 30000.0, prepared=ready, aero_damping=True)
    writer = BagWriter(out, flush_period_s=0.2)
    for topic in (topics.FREQUENCIES, topics.MODES, topics.STRUCTURE, topics.RUN_INFO,
                  topics.STATE):
        spec = topics.CONTRACT[topic]
        writer.add_topic(topic, spec.type,
                         [QosProfile(depth=spec.qos.depth, durability=spec.qos.durability)])
    clock = [1_700_000_000 * 10**9]

    def put(topic: str, msg: object) -> None:
        clock[0] += 1_000_000
        writer.write(topic, serialize_message(msg), clock[0])

    put(topics.FREQUENCIES, messages.frequencies_to_message(ready.basis.frequencies))
    put(topics.MODES, messages.modes_to_message(ready.basis))
    put(topics.STRUCTURE, messages.structure_to_message(vehicle.structure))
    a = vehicle.analysis
    info = messages.RunInfo(run_id="damped/run000", lambda_N=30000.0,
                            alpha_deg=vehicle.flight.alpha_deg, time_step_s=a.time_step,
                            end_time_s=a.end_time, compare_time_s=a.compare_time,
                            sweep_id="damped", station_count=vehicle.structure.station_count)
    put(topics.RUN_INFO, messages.run_info_to_message(info))
    names = topics.station_names(vehicle.structure.station_count)
    for i, t in enumerate(response.time):
        put(topics.STATE, messages.state_to_message(
            info.run_id, t, response.deflection[i], response.velocity[i],
            response.local_incidence[i], names))
    writer.close()
    return out, response


def test_slope_is_rebuilt_from_the_recorded_modes_with_aerodynamic_damping(tmp_path) -> None:
    bag, response = _modal_bag(tmp_path / "damped")
    samples = bag_tables(bag).samples.columns
    steps, stations = response.slope.shape
    assert "slope_rad" in samples and samples["slope_rad"].size == steps * stations
    slope = samples["slope_rad"].reshape(steps, stations)
    scale = np.max(np.abs(response.slope))
    assert np.max(np.abs(slope - response.slope)) <= 1e-10 * scale
    # with the damping α0 − α is not ψ: the slope was not read from the incidence
    alpha0 = math.radians(float(samples["alpha_deg"][0]))
    naive = alpha0 - samples["local_incidence_rad"].reshape(steps, stations)
    assert np.max(np.abs(naive - response.slope)) > 1e-3 * scale
    assert np.array_equal(samples["x_m"][:stations], response.stations_x)


def test_parquet_without_pyarrow_says_what_to_install(synthetic, tmp_path) -> None:
    out = tmp_path / "nothing"
    code = ("import sys; sys.modules['pyarrow'] = None; sys.modules['pyarrow.parquet'] = None\n"
            "from launchdiv_ros.cli import main\n"
            f"sys.exit(main(['export', {str(synthetic)!r}, '--out', {str(out)!r}]))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'pip install -e ".[export]"' in lines[0], result.stderr
    assert not out.exists()


def test_bad_bag_is_one_line_exit_2(tmp_path, capsys) -> None:
    assert main(["export", str(tmp_path / "missing"), "--format", "csv", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("launchdiv: bag error")
    assert not (tmp_path / "out").exists()


@pytest.mark.ros
@pytest.mark.slow
def test_recorded_run_exports_its_verdicts_and_slopes(tmp_path) -> None:
    pytest.importorskip("pyarrow")
    import ros_helpers as rh
    from dds import fresh_domain

    out = tmp_path / "bag"
    proc = subprocess.run(
        [sys.executable, "-m", "launchdiv_ros.cli", "run", str(SAMPLE), "--out", str(out),
         "--json", "--lambda", "105000,115000,125000", "--resolution", "coarse", "--no-report",
         "--single-process"],
        env=rh.isolated_env(fresh_domain()), capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)
    tables = tmp_path / "tables"
    assert main(["export", str(out), "--out", str(tables)]) == 0
    verdicts = pd.read_parquet(tables / "verdicts.parquet")
    mine = verdicts[verdicts.sweep_id == doc["sweep_id"]]
    assert list(mine.lambda_N) == [r["lambda_N"] for r in doc["runs"]]
    assert list(mine.delta_phi_rad) == [r["delta_phi_rad"] for r in doc["runs"]]
    samples = pd.read_parquet(tables / "samples.parquet")
    alpha0 = np.radians(samples.alpha_deg)
    assert np.max(np.abs(samples.slope_rad - (alpha0 - samples.local_incidence_rad))) < 1e-12
    sweeps = pd.read_parquet(tables / "sweeps.parquet")
    row = sweeps[sweeps.sweep_id == doc["sweep_id"]].iloc[0]
    assert row.lambda_div_N == pytest.approx(doc["lambda_div_N"], rel=1e-12)
