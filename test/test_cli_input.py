"""Bad command-line input: one line naming the option, the value and the rule, exit code 2,
no traceback, and nothing written, for every subcommand that takes the option."""

from __future__ import annotations

from pathlib import Path

import pytest

from launchdiv_ros import __version__
from launchdiv_ros.cli import SUBCOMMANDS, main

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = str(ROOT / "test" / "data" / "legacy_sample_vehicle.yaml")
MISSING_DIR = "/nonexistent-launchdiv-dir/sub"

CASES = [
    (["aero", SAMPLE, "--plot", f"{MISSING_DIR}/loads.png"], "--plot", "does not exist"),
    (["aero", SAMPLE, "--panels-json", f"{MISSING_DIR}/p.json"], "--panels-json",
     "does not exist"),
    (["aero", SAMPLE, "--panels-json", "/tmp"], "--panels-json", "is a directory"),
    (["aero", SAMPLE, "--resolution", "ultra"], "--resolution", "invalid choice"),
    (["aero", SAMPLE, "--mach", "1.0"], "mach = 1", "not supported"),
    (["modes", SAMPLE, "--plot", f"{MISSING_DIR}/m.png"], "--plot", "does not exist"),
    (["modes", SAMPLE, "--count", "0"], "--count = 0", "between 2"),
    (["respond", SAMPLE, "--lambda", "9000", "--alpha-deg", "30"], "--alpha-deg", "≤ 20°"),
    (["respond", SAMPLE, "--lambda", "9000", "--alpha-deg", "0"], "--alpha-deg", "≠ 0"),
    (["respond", SAMPLE, "--lambda", "9000", "--alpha-deg", "five"], "--alpha-deg",
     "must be a number"),
    (["respond", SAMPLE, "--lambda", "9000", "--plot", f"{MISSING_DIR}/r.png"], "--plot",
     "does not exist"),
    (["divergence", SAMPLE, "--alpha-deg", "-25"], "--alpha-deg", "≤ 20°"),
    (["divergence", SAMPLE, "--lambda", "1,abc"], "--lambda", "must be a number"),
    (["divergence", SAMPLE, "--lambda-range", "5:1:1"], "--lambda-range", "STOP must be"),
    (["divergence", SAMPLE, "--aero-coupling", "beam"], "--aero-coupling", "invalid choice"),
    (["respond", SAMPLE, "--lambda", "9000", "--aero-coupling", "fem"], "--aero-coupling",
     "invalid choice"),
    (["analyze", str(ROOT), "--report", f"{MISSING_DIR}/rep"], "--report", "does not exist"),
]


@pytest.mark.parametrize(("argv", "field", "rule"), CASES, ids=[" ".join(c[0][:1] + c[0][2:])
                                                               for c in CASES])
def test_bad_option_is_one_line_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str],
                                       field: str, rule: str) -> None:
    code = main(argv)
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2, captured.err
    assert len(lines) == 1, captured.err
    assert field in lines[0] and rule in lines[0], lines[0]
    assert "Traceback" not in captured.err
    assert captured.out == ""
    assert not Path(MISSING_DIR).exists()


def test_warning_above_ten_degrees_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["respond", SAMPLE, "--lambda", "100", "--alpha-deg", "12", "--json",
                 "--resolution", "coarse"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert err == ["launchdiv: warning: alpha_deg = 12: above 10°, outside the small-angle "
                   "range of the linear theory"]


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_every_subcommand_has_help(capsys: pytest.CaptureFixture[str], command: str) -> None:
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: launchdiv {command}") and "--help" in out


def test_version_and_no_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"launchdiv {__version__}"
    assert main([]) == 2
