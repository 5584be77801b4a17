"""The notebook API (launchdiv_ros/api.py, docs/api.md) and its worked example.

- examples/api_walkthrough.py, run as a user runs it, prints the numbers ``launchdiv
  divergence --json`` prints for the same vehicle and options, and reads a bag as DataFrames
  with the rows ``launchdiv export`` writes.
- Each API function returns what the command it stands for computes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import ork_support as ork
import pytest
from bag_support import SyntheticSweep, write_synthetic_sweep

from launchdiv_ros import api
from launchdiv_ros.cli import main

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"
EXAMPLE = ROOT / "examples" / "api_walkthrough.py"
LAMBDAS = "100000,110000,120000"  # brackets the sample's coarse λ_div (111.7 kN)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic_sweep(tmp_path_factory.mktemp("api") / "bag", SyntheticSweep())


def test_example_prints_what_the_cli_prints(bag, capsys) -> None:
    pytest.importorskip("pandas")
    result = subprocess.run([sys.executable, str(EXAMPLE), "--resolution", "coarse",
                             "--lambda", LAMBDAS, "--bag", str(bag), "--json"],
                            capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    mine = json.loads(result.stdout)
    assert main(["divergence", str(SAMPLE), "--lambda", LAMBDAS, "--resolution", "coarse",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert mine["lambda_div_N"] == cli["lambda_div_N"]
    assert mine["stability_boundary_N"] == cli["stability_boundary"]["lambda_N"]
    assert mine["verdict_margin_percent"] == cli["verdict"]["margin_percent"]
    assert [r["delta_phi_rad"] for r in mine["runs"]] == [r["delta_phi_rad"]
                                                          for r in cli["runs"]]
    assert [r["state"] for r in mine["runs"]] == [r["state"] for r in cli["runs"]]
    # the bag as DataFrames: every sample, verdict and sweep of launchdiv export's tables
    tables = api.bag_tables(bag)
    assert mine["bag"]["samples"] == tables.samples.rows == 4 * 19 * 5
    assert mine["bag"]["verdicts"] == tables.verdicts.rows == 4
    assert mine["bag"]["sweeps"] == 1
    assert mine["bag"]["lambda_div_N"] == [pytest.approx(8600.0, rel=1e-12)]


def test_api_functions_match_their_commands(tmp_path, capsys) -> None:
    vehicle = api.load_vehicle(SAMPLE)
    basis = api.modes(vehicle)
    assert basis.count == vehicle.analysis.modes and basis.frequencies[2] > 0.0
    assert main(["modes", str(SAMPLE), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["frequencies_rad_s"] == basis.frequencies.tolist()
    loads = api.loads(vehicle, resolution="coarse")
    assert loads.stations_x.tolist() == vehicle.structure.x.tolist()
    report = api.divergence(vehicle, [100000.0, 130000.0], resolution="coarse",
                            with_alpha_study=False)
    document = api.divergence_document(report)
    assert document["runs"][0]["lambda_N"] == 100000.0 and report.sweep.bracketed
    design = ork.write_ork(tmp_path / "d.ork", ork.design([ork.nose(), ork.body_tube(
        children=ork.trapezoid_fins())]))
    imported = api.import_openrocket(design, stations=8, mach=0.3, lambda_sweep=[100.0])
    assert imported.vehicle.structure.station_count == 8
    path = imported.write(tmp_path / "d.yaml")
    assert api.load_vehicle(path).name == imported.vehicle.name


def test_read_bag_frames_and_without_pandas(bag) -> None:
    pd = pytest.importorskip("pandas")
    frames = api.read_bag(bag)
    assert isinstance(frames.samples, pd.DataFrame)
    assert list(frames.verdicts.state) == ["stable", "stable", "unstable", "unstable"]
    assert frames.sweeps.lambda_div_N[0] == pytest.approx(8600.0, rel=1e-12)
    code = ("import sys; sys.modules['pandas'] = None\n"
            "from launchdiv_ros import api\n"
            f"try:\n    api.read_bag({str(bag)!r})\n"
            "except api.InputError as err:\n    print(err); sys.exit(3)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 3
    assert 'pip install -e ".[export]"' in result.stdout
