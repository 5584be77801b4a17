"""``launchdiv modes``: table, JSON, --count, --plot and --check through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from launchdiv_ros.cli import main
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.modal import BasisComparison, modal_basis

SAMPLE = Path(__file__).resolve().parent / "data" / "legacy_sample_vehicle.yaml"


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["modes", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_has_the_exact_keys_and_the_default_count(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, str(SAMPLE), "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"stations_x_m", "frequencies_rad_s", "modes", "normalisation"}
    vehicle = load_vehicle(str(SAMPLE))
    assert len(doc["frequencies_rad_s"]) == vehicle.analysis.modes
    expected = modal_basis(vehicle.structure, vehicle.analysis.modes)
    np.testing.assert_allclose(doc["frequencies_rad_s"], expected.frequencies, rtol=1e-12)
    assert doc["frequencies_rad_s"][:2] == [0.0, 0.0]
    assert doc["stations_x_m"] == vehicle.structure.x.tolist()
    for k, mode in enumerate(doc["modes"]):
        assert set(mode) == {"frequency_rad_s", "deflection", "slope"}
        assert mode["frequency_rad_s"] == doc["frequencies_rad_s"][k]
        np.testing.assert_allclose(mode["deflection"], expected.deflection[k], rtol=1e-12)
    assert np.all(np.diff(doc["frequencies_rad_s"][2:]) > 0)


@pytest.mark.parametrize(("count", "expected"), [("all", 20), ("5", 5), ("2", 2)])
def test_count_option(capsys: pytest.CaptureFixture[str], count: str, expected: int) -> None:
    code, out, _ = run(capsys, str(SAMPLE), "--count", count, "--json")
    assert code == 0
    assert len(json.loads(out)["modes"]) == expected


@pytest.mark.parametrize("count", ["1", "21", "abc", "3.5"])
def test_bad_count_is_exit_2_naming_the_option(capsys: pytest.CaptureFixture[str],
                                               count: str) -> None:
    code, out, err = run(capsys, str(SAMPLE), "--count", count)
    assert code == 2
    assert out == ""
    assert "--count" in err and len(err.strip().splitlines()) == 1


def test_table_lists_rigid_modes_first_and_the_check(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, str(SAMPLE), "--check")
    assert code == 0
    lines = out.splitlines()
    assert "rigid translation" in lines[2] and "rigid pitch" in lines[3]
    assert "ω [rad/s]" in lines[1] and "f [Hz]" in lines[1]
    check = [line for line in lines if line.startswith("check:")]
    assert len(check) == 1 and "(ok;" in check[0]
    frequency = float(check[0].split("frequency ")[1].split(",")[0])
    assert frequency < 1e-8
    assert "mode shapes, deflection" in out and "mode shapes, slope" in out


def test_check_with_json_keeps_stdout_one_document(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, str(SAMPLE), "--json", "--check")
    assert code == 0
    json.loads(out)
    assert "check:" in err and "ok" in err


def test_failed_check_exits_1(capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("launchdiv_ros.cli.modes.compare_bases",
                        lambda a, b, **_: BasisComparison(1e-3, 1e-2, False, False))
    code, out, _ = run(capsys, str(SAMPLE), "--check")
    assert code == 1
    assert "FAILED" in out


def test_plot_writes_a_png(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "modes.png"
    code, _, _ = run(capsys, str(SAMPLE), "--plot", str(target), "--count", "6")
    assert code == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert target.stat().st_size > 10_000


def test_plot_needs_a_png_name(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, str(SAMPLE), "--plot", str(tmp_path / "modes.jpg"))
    assert code == 2 and "--plot" in err


def test_missing_config_is_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, str(tmp_path / "nope.yaml"))
    assert code == 2 and err.startswith("launchdiv:")


def test_zero_rotary_inertia_vehicle_has_n_modes(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    text = SAMPLE.read_text()
    start = text.index("    rotary_inertia:")
    end = text.index("\n", start)
    config = tmp_path / "no_inertia.yaml"
    config.write_text(text[:start] + "    rotary_inertia: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"
                      + text[end:])
    code, out, _ = run(capsys, str(config), "--count", "all", "--json", "--check")
    assert code == 0
    assert len(json.loads(out)["modes"]) == 10
