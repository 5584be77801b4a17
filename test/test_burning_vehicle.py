"""A burning vehicle (docs/vehicle-config.md, structure.stations.propellant_* and propulsion): the
structure at any propellant fraction, the rules of the new fields, the sample traced to its parts,
and the trajectory RocketPy flies."""

from __future__ import annotations

import copy
import importlib.util
import json
import sys

import numpy as np
import pytest
from samples import ROOT, SAMPLE, SAMPLE_MOTOR, SAMPLE_TRAJECTORY

from launchdiv_ros.cli import main
from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.core.io import load_vehicle, parse_yaml_text, vehicle_from_mapping


@pytest.fixture(scope="module")
def sample_document() -> dict:
    return parse_yaml_text(SAMPLE.read_text())  # type: ignore[return-value]


def test_the_structure_at_a_propellant_fraction() -> None:
    vehicle = load_vehicle(str(SAMPLE))
    s = vehicle.structure
    assert s.has_propellant and s.propellant_total == pytest.approx(48.4986, abs=1e-3)
    full = s.at_propellant_fraction(1.0)
    np.testing.assert_array_equal(full.mass, s.mass)
    np.testing.assert_array_equal(full.rotary_inertia, s.rotary_inertia)
    half = s.at_propellant_fraction(0.5)
    np.testing.assert_allclose(half.mass, s.mass - 0.5 * s.propellant_mass, rtol=1e-15)
    np.testing.assert_allclose(half.rotary_inertia,
                               s.rotary_inertia - 0.5 * s.propellant_rotary_inertia, rtol=1e-15)
    np.testing.assert_allclose(half.propellant_mass, 0.5 * s.propellant_mass)
    burnt = s.burnt_out
    np.testing.assert_array_equal(burnt.mass, s.mass - s.propellant_mass)
    assert not burnt.has_propellant
    assert burnt.total_mass == pytest.approx(84.016, abs=1e-3)
    assert burnt.centre_of_mass < s.centre_of_mass  # the grain sits aft of the dry centre
    np.testing.assert_array_equal(burnt.flexural_rigidity, s.flexural_rigidity)
    # halfway, then burning half of what is left, is a quarter left
    np.testing.assert_allclose(half.at_propellant_fraction(0.5).mass,
                               s.at_propellant_fraction(0.25).mass, rtol=1e-14)
    with pytest.raises(ConfigError, match=r"propellant_fraction = 1.2: must be in \[0, 1\]"):
        s.at_propellant_fraction(1.2)


def test_a_vehicle_without_propellant_is_the_same_at_every_fraction() -> None:
    from samples import LEGACY_SAMPLE

    structure = load_vehicle(str(LEGACY_SAMPLE)).structure
    assert not structure.has_propellant
    assert structure.at_propellant_fraction(0.0) is structure


def test_the_propulsion_schedule() -> None:
    burn = load_vehicle(str(SAMPLE)).propulsion
    assert burn is not None and burn.burn_time == pytest.approx(4.444)
    assert burn.propellant_fraction(-1.0) == 1.0 and burn.propellant_fraction(9.0) == 0.0
    assert float(burn.propellant_fraction(burn.schedule_time[5])) == burn.schedule_fraction[5]
    from launchdiv_ros.core.vehicle import Propulsion

    linear = Propulsion(burn_time=4.0)
    assert float(linear.propellant_fraction(1.0)) == pytest.approx(0.75)
    assert "constant mass flow" in linear.schedule_rule


def _set(path: str, value):
    def edit(document: dict) -> None:
        *parents, last = path.split(".")
        node = document
        for key in parents:
            node = node[key]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return edit


BAD = [
    ("propellant negative", _set("structure.stations.propellant_mass",
                                 [0.0] * 7 + [-1.0] + [8.0831] * 5 + [0.0]),
     "structure.stations.propellant_mass[7] = -1: must be ≥ 0"),
    ("propellant above the mass", _set("structure.stations.propellant_mass",
                                       [0.0] * 7 + [10.4151] + [8.0831] * 5 + [0.0]),
     "structure.stations.propellant_mass[7] = 10.4151: must leave a burnt-out mass"),
    ("propellant list short", _set("structure.stations.propellant_mass", [1.0, 2.0]),
     "structure.stations.propellant_mass = <list of 2>: must have 14 values"),
    ("propellant inertia above J", _set("structure.stations.propellant_rotary_inertia",
                                        [0.0] * 7 + [0.2] + [0.09113] * 5 + [0.0]),
     "structure.stations.propellant_rotary_inertia[7] = 0.2: must be ≤ rotary_inertia[7]"),
    ("propellant inertia alone", _set("structure.stations.propellant_mass", None),
     "structure.stations.propellant_rotary_inertia = <given alone>"),
    ("burn time zero", _set("propulsion.burn_time", 0.0), "propulsion.burn_time = 0: must be in"),
    ("burn time a word", _set("propulsion.burn_time", "long"),
     "propulsion.burn_time = 'long': must be a number"),
    ("schedule not from zero", _set("propulsion.schedule.time",
                                    [0.1] + [0.02 + 0.2 * k for k in range(1, 21)] + [4.444]),
     "propulsion.schedule.time[0] = 0.1: must be 0 (ignition)"),
    ("schedule past the burn", _set("propulsion.burn_time", 4.0),
     "propulsion.schedule.time[21] = 4.444: must end at propulsion.burn_time = 4 s"),
    ("fraction rising", _set("propulsion.schedule.propellant_fraction",
                             [1.0, 0.9, 0.95] + [0.5] * 18 + [0.0]),
     "propulsion.schedule.propellant_fraction[2] = 0.95: must not rise"),
    ("fraction not full at ignition", _set("propulsion.schedule.propellant_fraction",
                                           [0.9] + [0.5] * 20 + [0.0]),
     "propulsion.schedule.propellant_fraction[0] = 0.9: must be 1"),
    ("schedule half given", _set("propulsion.schedule.time", None),
     "propulsion.schedule.time = <missing>: is required"),
    ("unknown propulsion key", _set("propulsion.burn_rate", 3.0),
     "propulsion.burn_rate = <unknown key>"),
]


@pytest.mark.parametrize("name, edit, says", BAD, ids=[b[0] for b in BAD])
def test_bad_propellant_fields_are_one_line_exit_2(name, edit, says, sample_document, tmp_path,
                                                   capsys) -> None:
    from ruamel.yaml import YAML

    document = copy.deepcopy(sample_document)
    if name == "propellant inertia alone":
        del document["propulsion"]
    edit(document)
    path = tmp_path / "vehicle.yaml"
    with path.open("w") as stream:
        YAML(typ="safe", pure=True).dump(document, stream)
    code = main(["validate", str(path)])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert captured.err.count("\n") == 1 and says in captured.err, captured.err


def test_propulsion_without_propellant_is_refused(sample_document) -> None:
    document = copy.deepcopy(sample_document)
    del document["structure"]["stations"]["propellant_mass"]
    del document["structure"]["stations"]["propellant_rotary_inertia"]
    with pytest.raises(ConfigError, match=r"propulsion = <given>: needs structure\.stations\."
                                          r"propellant_mass"):
        vehicle_from_mapping(document)


def test_validate_checks_the_burnt_out_structure(sample_document, tmp_path, capsys) -> None:
    """The burnt-out structure is lighter, its first elastic period shorter, and so its auto
    end time: a time step the full vehicle fits and the burnt-out one does not is refused at
    validate, naming the propellant field."""
    from ruamel.yaml import YAML

    document = copy.deepcopy(sample_document)
    document["analysis"]["time_step"] = 0.03  # full: end 0.0346 s; burnt out: shorter
    path = tmp_path / "vehicle.yaml"
    with path.open("w") as stream:
        YAML(typ="safe", pure=True).dump(document, stream)
    vehicle_from_mapping(document)  # the file alone is valid
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "structure.stations.propellant_mass = <burnt out>" in err
    assert "analysis.time_step" in err


def test_validate_prints_the_propellant(capsys) -> None:
    assert main(["validate", str(SAMPLE), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["propellant_mass_kg"] == pytest.approx(48.4986, abs=1e-3)
    assert summary["burnt_out_mass_kg"] == pytest.approx(84.016, abs=1e-3)
    assert summary["burn_time_s"] == pytest.approx(4.444)
    assert summary["length_to_diameter"] == pytest.approx(20.0)
    assert main(["validate", str(SAMPLE)]) == 0
    text = capsys.readouterr().out
    assert "propellant           48.5 kg" in text and "burnt out            84.02 kg" in text


def test_the_sample_matches_its_derivation() -> None:
    """bench/derive_sample_vehicle.py derives every station from the parts; the committed sample
    and its motor file must hold the same numbers."""
    spec = importlib.util.spec_from_file_location("derive_sample_vehicle",
                                                  ROOT / "bench" / "derive_sample_vehicle.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["derive_sample_vehicle"] = module
    spec.loader.exec_module(module)
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        derived = module.report()
    assert module.check(derived) == []


@pytest.mark.skipif(importlib.util.find_spec("rocketpy") is None,
                    reason="RocketPy is not installed (pip install -e \".[trajectory]\")")
def test_rocketpy_flies_the_sample_as_committed(tmp_path, capsys) -> None:
    """launchdiv trajectory on the sample: RocketPy's ascent, written whole, with its
    assumptions, and the committed config/sample_trajectory.csv is that flight."""
    from launchdiv_ros.core.flight.trajectory import read_trajectory

    out = tmp_path / "flight.csv"
    code = main(["trajectory", str(SAMPLE), "--motor", str(SAMPLE_MOTOR), "-o", str(out),
                 "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    flown = read_trajectory(out)
    committed = read_trajectory(SAMPLE_TRAJECTORY)
    assert flown.row_count == committed.row_count
    for name in ("altitude", "mach", "dynamic_pressure", "propellant_fraction"):
        np.testing.assert_allclose(getattr(flown, name), getattr(committed, name), rtol=1e-3,
                                   atol=1e-3 * float(np.max(getattr(committed, name))))
    assert summary["max_mach"] == pytest.approx(float(np.max(committed.mach)), rel=1e-3)
    assert 15e3 < summary["apogee_m"] < 20e3 and 2.5 < summary["max_mach"] < 3.0
    assert any(note.startswith("drag:") for note in flown.notes)
    burnout = flown.time[np.flatnonzero(flown.propellant_fraction == 0.0)[0]]
    assert burnout == pytest.approx(4.444, abs=0.011)
    assert out.stat().st_mode & 0o044  # readable like any file open() writes


def test_trajectory_needs_a_propellant_model(tmp_path, capsys) -> None:
    from samples import LEGACY_SAMPLE

    out = tmp_path / "flight.csv"
    code = main(["trajectory", str(LEGACY_SAMPLE), "--motor", str(SAMPLE_MOTOR), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert "propellant_mass" in err and err.count("\n") == 1
