"""``launchdiv aero``: exact JSON keys, plausible loads, panel dump, plots, exit codes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from launchdiv_ros.cli import main
from launchdiv_ros.core.aero.barrowman import total, vehicle_estimate
from launchdiv_ros.core.io import load_vehicle

SAMPLE = str(Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml")


def run_json(capsys, *extra: str) -> dict:
    code = main(["aero", SAMPLE, "--resolution", "coarse", "--json", *extra])
    out = capsys.readouterr().out
    assert code == 0
    return json.loads(out)  # exactly one JSON document


def test_json_document_keys_and_plausible_loads(capsys):
    doc = run_json(capsys, "--mach", "0.3")
    assert list(doc) == ["mach", "method", "reference_area_m2", "reference_length_m", "panel_count",
                         "stations_x_m", "cn_alpha_per_rad", "cm_alpha_per_rad", "total"]
    assert list(doc["total"]) == ["cn_alpha_per_rad", "x_cp_m", "cm_alpha_nose_per_rad"]
    vehicle = load_vehicle(SAMPLE)
    n = vehicle.structure.x.size
    assert len(doc["stations_x_m"]) == len(doc["cn_alpha_per_rad"]) == n
    assert len(doc["cm_alpha_per_rad"]) == n
    assert doc["mach"] == 0.3
    assert doc["reference_area_m2"] == pytest.approx(math.pi * 0.16**2 / 4)
    cn = doc["cn_alpha_per_rad"]
    assert sum(cn) == pytest.approx(doc["total"]["cn_alpha_per_rad"], rel=1e-12)
    # The nose (first two segments) and the fins (last segment) carry the lift.
    assert sum(cn[:2]) == pytest.approx(2.0, rel=0.1)
    assert cn[-1] > 0.7 * sum(cn)
    estimate = total(vehicle_estimate(vehicle, mach=0.3))
    assert doc["total"]["cn_alpha_per_rad"] == pytest.approx(estimate.cn_alpha, rel=0.25)
    assert doc["total"]["x_cp_m"] == pytest.approx(estimate.x_cp, abs=0.25)
    assert doc["total"]["x_cp_m"] == pytest.approx(
        -doc["total"]["cm_alpha_nose_per_rad"] * 0.16 / doc["total"]["cn_alpha_per_rad"])


def test_panels_json_and_plots(capsys, tmp_path):
    panels = tmp_path / "panels.json"
    plot = tmp_path / "loads.png"
    code = main(["aero", SAMPLE, "--resolution", "coarse", "--alpha-deg", "4", "--mach", "0",
                 "--panels-json", str(panels), "--plot", str(plot)])
    out = capsys.readouterr().out
    assert code == 0 and "total C_Nα" in out
    data = json.loads(panels.read_text())
    assert data["freestream_speed"] == 1.0
    first = data["panels"][0]
    assert set(first) == {"centroid", "normal", "area", "cp", "velocity"}
    assert len(first["centroid"]) == len(first["normal"]) == len(first["velocity"]) == 3
    # At M = 0 the velocity is tangent to the panel (σ = −V∞·n cancels the normal component),
    # except on the base face, which the stream-tube base model leaves open to the dead air.
    worst = max(abs(sum(v * n for v, n in zip(p["velocity"], p["normal"], strict=True)))
                for p in data["panels"] if abs(p["normal"][0]) < 0.999)
    assert worst < 1e-9
    assert plot.stat().st_size > 10_000
    assert (tmp_path / "loads_cp.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["--mach", "1.0"], "transonic"),
    (["--mach", "-0.1"], "--mach"),
    (["--alpha-deg", "40"], "--alpha-deg"),
])
def test_bad_options_exit_2(capsys, args, message):
    code = main(["aero", SAMPLE, "--resolution", "coarse", *args])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1
