"""The trajectory CSV (docs/vehicle-config.md, "Trajectory files") and the RASP motor file: every
malformed file is one line naming the line, the column and the rule, exit 2, nothing written."""

from __future__ import annotations

import numpy as np
import pytest
from samples import SAMPLE, SAMPLE_MOTOR, SAMPLE_TRAJECTORY

from launchdiv_ros.cli import main
from launchdiv_ros.core.flight.trajectory import (
    Trajectory,
    TrajectoryError,
    read_trajectory,
    trajectory_csv_text,
)
from launchdiv_ros.core.io.rasp_motor import MotorFileError, parse_eng, read_eng

HEADER = "time_s,altitude_m,mach,dynamic_pressure_pa,propellant_fraction"
GOOD = [HEADER, "0,0,0,0,1", "1,100,0.5,20000,0.6", "2,400,0.8,45000,0.2", "3,800,0.7,40000,0"]


def _with(row: int, text: str) -> str:
    lines = list(GOOD)
    lines[row] = text
    return "\n".join(lines) + "\n"


# (name, file text, what the one line must say)
MALFORMED = [
    ("time going back", _with(3, "0.5,400,0.8,45000,0.2"),
     ["line 4 (row 3)", "column time_s = 0.5", "greater than the previous row's 1 s"]),
    ("time repeated", _with(3, "1,400,0.8,45000,0.2"), ["line 4", "column time_s", "increasing"]),
    ("negative q", _with(2, "1,100,0.5,-20,0.6"),
     ["line 3 (row 2)", "column dynamic_pressure_pa = -20", "[0, 1e+07] Pa"]),
    ("NaN Mach", _with(2, "1,100,nan,20000,0.6"), ["line 3", "column mach = nan", "finite"]),
    ("NaN q", _with(2, "1,100,0.5,NaN,0.6"), ["line 3", "column dynamic_pressure_pa", "finite"]),
    ("infinite altitude", _with(2, "1,inf,0.5,20000,0.6"), ["line 3", "column altitude_m"]),
    ("not a number", _with(2, "1,100,fast,20000,0.6"),
     ["line 3", "column mach = 'fast'", "must be a number"]),
    ("missing Mach column", "time_s,altitude_m,dynamic_pressure_pa\n0,0,0\n1,100,200\n",
     ["line 1", "lacks the column 'mach'"]),
    ("missing q column", "time_s,altitude_m,mach\n0,0,0\n1,100,0.5\n",
     ["line 1", "lacks the column 'dynamic_pressure_pa'"]),
    ("misspelt column", "time_s,altitude_m,mach,dynamic_pressure_pa,propelant_fraction\n",
     ["line 1", "'propelant_fraction'", "did you mean 'propellant_fraction'"]),
    ("no header", "0,0,0,0\n1,100,0.5,20000\n", ["line 1", "must be the header"]),
    ("duplicate column", "time_s,altitude_m,mach,mach,dynamic_pressure_pa\n",
     ["line 1", "'mach' appears twice"]),
    ("short row", _with(2, "1,100,0.5,20000"), ["line 3", "4 values", "5 columns"]),
    ("fraction rising", _with(3, "2,400,0.8,45000,0.9"),
     ["line 4", "column propellant_fraction = 0.9", "must not rise"]),
    ("fraction above 1", _with(1, "0,0,0,0,1.5"), ["line 2", "column propellant_fraction"]),
    ("Mach past 10", _with(2, "1,100,12,20000,0.6"), ["line 3", "column mach = 12"]),
    ("one row", f"{HEADER}\n0,0,0,0,1\n", ["1 data rows", "at least 2"]),
    ("only comments", "# nothing\n", ["no header row"]),
]


@pytest.mark.parametrize("name, text, says", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_trajectory_is_one_line_exit_2(name, text, says, tmp_path, capsys) -> None:
    csv = tmp_path / "flight.csv"
    csv.write_text(text)
    plot = tmp_path / "envelope.png"
    code = main(["envelope", str(SAMPLE), "--trajectory", str(csv), "--plot", str(plot)])
    captured = capsys.readouterr()
    assert code == 2, name
    assert captured.out == "" and not plot.exists()
    assert captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("launchdiv: trajectory error: ")
    for fragment in says:
        assert fragment in captured.err, (fragment, captured.err)


def test_divergence_at_a_time_refuses_the_same_files(tmp_path, capsys) -> None:
    csv = tmp_path / "flight.csv"
    csv.write_text(_with(2, "1,100,0.5,-20,0.6"))
    code = main(["divergence", str(SAMPLE), "--trajectory", str(csv), "--time", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "column dynamic_pressure_pa" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, says", [
    (["--time", "1"], "--trajectory and --time: give both"),
    (["--trajectory", "X", "--time", "1"], "no such trajectory file"),
    (["--trajectory", "GOOD", "--time", "99"], "must lie within the trajectory [0, 3] s"),
    (["--trajectory", "GOOD", "--time", "2.5"], "not supported"),
])
def test_divergence_time_options_are_checked(argv, says, tmp_path, capsys) -> None:
    csv = tmp_path / "good.csv"
    csv.write_text("\n".join([*GOOD[:-1], "3,800,1.2,60000,0"]) + "\n")
    argv = [str(csv) if a == "GOOD" else a for a in argv]
    code = main(["divergence", str(SAMPLE), *argv])
    err = capsys.readouterr().err
    assert code == 2 and says in err and err.count("\n") == 1, err


def test_trajectory_round_trips_through_its_csv(tmp_path) -> None:
    t = np.linspace(0.0, 2.0, 21)
    original = Trajectory(time=t, altitude=50.0 * t**2, mach=0.3 * t,
                          dynamic_pressure=1e4 * t**2, propellant_fraction=1.0 - t / 2.0,
                          speed=100.0 * t)
    text = trajectory_csv_text(original, ["an assumption"])
    path = tmp_path / "round.csv"
    path.write_text(text)
    back = read_trajectory(path)
    assert back.notes == ("an assumption",)
    assert back.columns == original.columns
    for name in ("time", "altitude", "mach", "dynamic_pressure", "propellant_fraction", "speed"):
        np.testing.assert_allclose(getattr(back, name), getattr(original, name), rtol=1e-8)
    c = back.condition(1.05)
    assert c.mach == pytest.approx(0.315) and c.propellant_fraction == pytest.approx(0.475)


def test_trajectory_built_in_code_is_checked_too() -> None:
    with pytest.raises(TrajectoryError, match="row 2, column time_s"):
        Trajectory(time=[0.0, 1.0, 1.0], altitude=[0, 0, 0], mach=[0, 0, 0],
                   dynamic_pressure=[0, 0, 0])
    with pytest.raises(TrajectoryError, match="column mach: 2 values"):
        Trajectory(time=[0.0, 1.0, 2.0], altitude=[0, 0, 0], mach=[0, 0],
                   dynamic_pressure=[0, 0, 0])


def test_the_committed_sample_trajectory_is_valid() -> None:
    trajectory = read_trajectory(SAMPLE_TRAJECTORY)
    assert trajectory.columns == ("time_s", "altitude_m", "mach", "dynamic_pressure_pa",
                                  "propellant_fraction", "speed_m_s")
    assert any(note.startswith("drag:") for note in trajectory.notes)
    assert any(note.startswith("launch site:") for note in trajectory.notes)
    assert trajectory.propellant_fraction[0] == 1.0 and trajectory.propellant_fraction[-1] == 0.0


def test_a_trajectory_file_that_is_not_a_file_is_refused(tmp_path, capsys) -> None:
    code = main(["envelope", str(SAMPLE), "--trajectory", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "not a regular trajectory file" in err


# --- the RASP motor file -----------------------------------------------------------------------

def test_the_sample_motor_matches_the_vehicle_file() -> None:
    from launchdiv_ros.core.io import load_vehicle

    motor = read_eng(SAMPLE_MOTOR)
    vehicle = load_vehicle(str(SAMPLE))
    assert motor.propellant_mass_kg == pytest.approx(vehicle.structure.propellant_total,
                                                     abs=1e-3)
    assert motor.burn_time == pytest.approx(vehicle.propulsion.burn_time)
    np.testing.assert_allclose(vehicle.propulsion.schedule_fraction,
                               motor.propellant_fraction(vehicle.propulsion.schedule_time),
                               atol=6e-6)
    assert motor.specific_impulse == pytest.approx(237.1, abs=0.1)
    assert motor.time[0] == 0.0 and motor.thrust[0] == 0.0 and motor.thrust[-1] == 0.0


@pytest.mark.parametrize("text, says", [
    ("M1 200 2500 P 48 75 x\n0.1 100\n1 50\n", "the last thrust point = 50 N: must be 0"),
    ("M1 200 2500 P 48 75\n0.1 100\n1 0\n", "7 fields, got 6"),
    ("M1 200 2500 P 48 40 x\n0.1 100\n1 0\n", "must be ≥ the propellant mass"),
    ("M1 200 2500 P 48 75 x\n0.5 100\n0.4 50\n1 0\n", "line 3: time = 0.4"),
    ("M1 200 2500 P 48 75 x\n0.1 -5\n1 0\n", "thrust = -5"),
    ("M1 200 2500 P 48 75 x\n0.1 abc\n1 0\n", "thrust = 'abc': must be a number"),
    ("; only a comment\n", "no header line"),
    ("M1 200 2500 P 48 75 x\n0.1 100\n1 0\nM2 100 200 P 1 2 y\n", "one motor a file"),
])
def test_malformed_motor_file_is_one_line(text, says) -> None:
    with pytest.raises(MotorFileError, match=None) as caught:
        parse_eng(text, "m.eng")
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_a_curve_starting_after_zero_starts_from_zero() -> None:
    motor = parse_eng("M1 200 2500 P 1 2 x\n0.5 100\n1.5 100\n2 0\n")
    assert motor.time[0] == 0.0 and motor.thrust[0] == 0.0
    assert motor.total_impulse == pytest.approx(25.0 + 100.0 + 25.0)
    assert motor.propellant_fraction(0.5) == pytest.approx(1 - 25 / 150)


@pytest.mark.parametrize("extra, says", [
    (["--drag-curve", "CD"], "line 3, column cd = -0.4: must be > 0"),
    (["--inclination", "5"], "--inclination = 5.0: must be in [10, 90] deg"),
    (["--rail-length", "0"], "--rail-length = 0.0: must be in [0.1, 100] m"),
    (["--elevation", "nan"], "--elevation = nan"),
])
def test_trajectory_options_are_checked_before_flying(extra, says, tmp_path, capsys) -> None:
    curve = tmp_path / "cd.csv"
    curve.write_text("mach,cd\n0,0.45\n1,-0.4\n")
    out = tmp_path / "flight.csv"
    argv = [str(curve) if a == "CD" else a for a in extra]
    code = main(["trajectory", str(SAMPLE), "--motor", str(SAMPLE_MOTOR), "-o", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert says in err and err.count("\n") == 1, err
