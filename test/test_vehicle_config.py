"""The vehicle model: the sample loads, YAML 1.2 numbers, and every malformed config is refused
with a one-line error naming its field (exit code 2, no traceback)."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from launchdiv_ros.cli import main
from launchdiv_ros.core.errors import ConfigError, InputError, UnsupportedError
from launchdiv_ros.core.io import load_vehicle
from launchdiv_ros.core.io.yaml_vehicle import parse_yaml_text, vehicle_from_mapping
from launchdiv_ros.core.vehicle import ConfigWarning

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"


def sample_data() -> dict:
    return parse_yaml_text(SAMPLE.read_text())  # type: ignore[return-value]


def test_sample_loads_with_its_stated_properties() -> None:
    v = load_vehicle(str(SAMPLE))
    assert v.geometry.length == pytest.approx(3.68, abs=1e-12)
    assert v.slenderness == pytest.approx(23.0, rel=1e-12)
    assert v.structure.station_count == 10
    assert v.geometry.fins is not None and v.geometry.fins.count == 4
    assert v.reference.area == pytest.approx(math.pi * 0.16**2 / 4, rel=1e-12)
    m, x = v.structure.mass, v.structure.x
    assert v.structure.total_mass == pytest.approx(float(m.sum()))
    assert v.structure.centre_of_mass == pytest.approx(float((m * x).sum() / m.sum()))
    # Defaults are the paper's.
    a = v.analysis
    assert (a.time_step, a.end_time, a.compare_time, a.modes) == (0.001, 0.018, 0.015, 9)
    assert a.alpha_study_deg == (1.0, 2.0, 5.0)


def test_arrays_are_immutable() -> None:
    v = load_vehicle(str(SAMPLE))
    with pytest.raises(ValueError):
        v.structure.mass[0] = 1.0
    with pytest.raises(AttributeError):
        v.name = "x"  # type: ignore[misc]


def test_round_trip_through_yaml_gives_the_same_vehicle(tmp_path: Path) -> None:
    original = load_vehicle(str(SAMPLE))
    data = sample_data()
    path = tmp_path / "again.yaml"
    path.write_text(yaml.safe_dump(json.loads(json.dumps(data))))
    again = load_vehicle(str(path))
    assert again.summary() == original.summary()
    assert again.analysis == original.analysis


def test_engineering_numbers_load_as_numbers() -> None:
    # PyYAML (YAML 1.1) reads 3.8e6 as the string '3.8e6'; the project's loader must not.
    assert yaml.safe_load("v: 3.8e6")["v"] == "3.8e6"
    data = sample_data()
    text = SAMPLE.read_text().replace("2.9e5, 2.9e5]", "3.8e6, 2.9e5]")
    parsed = parse_yaml_text(text)
    v = vehicle_from_mapping(parsed)
    assert v.structure.flexural_rigidity[-2] == 3.8e6
    assert data["structure"]["flexural_rigidity"][0] == 1.6e5


def test_default_area_and_lambda_range() -> None:
    data = sample_data()
    data["analysis"]["lambda_sweep"] = {"start": 1000, "stop": 2000, "step": 250}
    v = vehicle_from_mapping(data)
    assert v.analysis.lambda_values == (1000.0, 1250.0, 1500.0, 1750.0, 2000.0)
    data["analysis"]["lambda_sweep"] = [100, 200.5]
    assert vehicle_from_mapping(data).analysis.lambda_values == (100.0, 200.5)


def test_alpha_above_ten_degrees_warns() -> None:
    data = sample_data()
    data["flight"]["alpha_deg"] = 12.0
    with pytest.warns(ConfigWarning, match="flight.alpha_deg"):
        vehicle_from_mapping(data)


def test_profile_geometry_for_validation_bodies() -> None:
    data = sample_data()
    n = 41
    theta = [math.pi * (1 - i / (n - 1)) for i in range(n)]
    radius = 0.5
    xs = [radius * (1 + math.cos(t)) for t in theta]
    rs = [radius * math.sin(t) for t in theta]
    rs[0] = rs[-1] = 0.0
    data["geometry"] = {"profile": {"x": xs, "radius": rs, "base": "closed"}}
    data["structure"]["stations"]["x"] = [0.05 + 0.1 * i for i in range(10)]
    v = vehicle_from_mapping(data)
    assert v.geometry.length == pytest.approx(1.0)
    assert v.geometry.radius(0.5) == pytest.approx(0.5, rel=1e-12)
    assert v.geometry.base_radius == 0.0


def _set(path: str, value: object):
    def mutate(d: dict) -> None:
        keys = path.split(".")
        target = d
        for k in keys[:-1]:
            target = target[int(k)] if isinstance(target, list) else target[k]
        last = keys[-1]
        if value is DELETE:
            del target[last]
        elif isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return mutate


DELETE = object()

# (case id, mutation, the field the message must name, a fragment of the rule)
MALFORMED = [
    ("missing-name", _set("name", DELETE), "name", "is required"),
    ("empty-name", _set("name", "  "), "name", "non-empty"),
    ("unknown-top", lambda d: d.update(flght={}), "flght", "did you mean 'flight'"),
    ("unknown-nested", lambda d: d["geometry"]["nose"].update(lenght=1.0),
     "geometry.nose.lenght", "did you mean 'length'"),
    ("diameter-negative", _set("reference.diameter", -0.1), "reference.diameter", "> 0"),
    ("area-zero", _set("reference.area", 0.0), "reference.area", "> 0"),
    ("nose-shape", _set("geometry.nose.shape", "bullet"), "geometry.nose.shape", "one of"),
    ("nose-length", _set("geometry.nose.length", 0), "geometry.nose.length", "> 0"),
    ("section-length", _set("geometry.sections.0.length", -3.0), "geometry.sections[0].length",
     "> 0"),
    ("base-kind", _set("geometry.base", "open"), "geometry.base", "one of"),
    ("mass-not-a-number", _set("structure.stations.mass.2", "heavy"),
     "structure.stations.mass[2]", "must be a number"),
    ("mass-negative", _set("structure.stations.mass.4", -1.0), "structure.stations.mass[4]",
     "> 0"),
    ("rigidity-negative", _set("structure.flexural_rigidity.3", -2e5),
     "structure.flexural_rigidity[3]", "> 0"),
    ("rigidity-length", lambda d: d["structure"]["flexural_rigidity"].pop(),
     "structure.flexural_rigidity", "must have 9 values"),
    ("inertia-negative", _set("structure.stations.rotary_inertia.0", -0.01),
     "structure.stations.rotary_inertia[0]", ">= 0"),
    ("mass-length", lambda d: d["structure"]["stations"]["mass"].append(1.0),
     "structure.stations.mass", "must have 10 values"),
    ("x-not-increasing", _set("structure.stations.x.3", 0.5), "structure.stations.x[3]",
     "strictly increasing"),
    ("x-off-body", _set("structure.stations.x.9", 4.0), "structure.stations.x[9]",
     "must lie on the body"),
    ("x-infinite", _set("structure.stations.x.0", math.inf), "structure.stations.x[0]",
     "finite"),
    ("x-nan", _set("structure.stations.x.1", math.nan), "structure.stations.x[1]", "finite"),
    ("fin-count", _set("geometry.fins.count", 2.5), "geometry.fins.count", "integer"),
    ("fin-span", _set("geometry.fins.span", 0.0), "geometry.fins.span", "> 0"),
    ("fin-chord", _set("geometry.fins.root_chord", -0.2), "geometry.fins.root_chord", "> 0"),
    ("fin-off-body", _set("geometry.fins.root_leading_edge_x", 3.6),
     "geometry.fins.root_leading_edge_x", "must lie on the body"),
    ("fin-missing-field", _set("geometry.fins.thickness", DELETE), "geometry.fins.thickness",
     "is required"),
    ("mach-negative", _set("flight.mach", -0.2), "flight.mach", "must be in [0, 10]"),
    ("alpha-too-large", _set("flight.alpha_deg", 25.0), "flight.alpha_deg", "≤ 20"),
    ("reference-lambda", _set("flight.reference_lambda", 0.0), "flight.reference_lambda",
     "must be in [1e-06, 1e+09] N"),
    ("time-step", _set("analysis.time_step", 0.0), "analysis.time_step", "> 0"),
    ("too-many-steps", lambda d: d["analysis"].update(time_step=1e-6, end_time=2.0,
                                                      compare_time=0.015),
     "analysis.time_step", "at most 1e+06"),
    ("time-step-below-floor", _set("analysis.time_step", 1.8e-8), "analysis.time_step",
     "must be in [1e-07, 1] s"),
    ("compare-after-end", _set("analysis.compare_time", 0.05), "analysis.compare_time",
     "≤ end_time"),
    ("modes-too-many", _set("analysis.modes", 40), "analysis.modes", "degrees of freedom"),
    ("modes-too-few", _set("analysis.modes", 1), "analysis.modes", "≥ 2"),
    ("sweep-step", _set("analysis.lambda_sweep.step", -5), "analysis.lambda_sweep.step", "> 0"),
    ("sweep-list-order", _set("analysis.lambda_sweep", [9000, 8000]),
     "analysis.lambda_sweep[1]", "increasing"),
    ("alpha-study", _set("analysis.alpha_study_deg", [1, 30]), "analysis.alpha_study_deg[1]",
     "≤ 20"),
    ("nose-and-profile", lambda d: d["geometry"].update(profile={"x": [0, 1, 2],
                                                                  "radius": [0, 1, 0]}),
     "geometry.", "not both"),
    ("structure-not-mapping", _set("structure", [1, 2, 3]), "structure", "mapping"),
    ("compare-time-word", _set("analysis.compare_time", "soon"), "analysis.compare_time",
     "must be a number (s) or auto"),
    ("end-time-word", _set("analysis.end_time", "later"), "analysis.end_time",
     "must be a number (s) or auto"),
    ("auto-compare-after-end", _set("analysis.compare_time", "auto"), "analysis.end_time",
     "must be ≥ compare_time = 0.04019 s (1.105 × first elastic period"),
    ("auto-end-too-many-steps", lambda d: d["analysis"].update(time_step=1e-7, end_time="auto",
                                                               compare_time=0.5),
     "analysis.time_step", "at most 1e+06"),
    ("aero-damping-word", _set("analysis.aero_damping", "yes"), "analysis.aero_damping",
     "must be true or false"),
    ("aero-damping-at-rest", lambda d: (d["analysis"].update(aero_damping=True),
                                        d["flight"].update(mach=0.0)),
     "analysis.aero_damping", "needs flight.mach > 0"),
    ("aero-coupling-word", _set("analysis.aero_coupling", "beam"), "analysis.aero_coupling",
     "must be one of strip, panel"),
    ("aero-coupling-supersonic", lambda d: (d["analysis"].update(aero_coupling="panel"),
                                            d["flight"].update(mach=2.0)),
     "analysis.aero_coupling", "not available at mach = 2 (supersonic_panel)"),
    ("speed-of-sound-low", _set("flight.speed_of_sound", 3.4), "flight.speed_of_sound",
     "must be in [50, 2000] m/s"),
    ("speed-of-sound-word", _set("flight.speed_of_sound", "fast"), "flight.speed_of_sound",
     "must be a number"),
]


@pytest.mark.parametrize(("case", "mutate", "field", "rule"), MALFORMED,
                         ids=[m[0] for m in MALFORMED])
def test_malformed_config_is_refused_naming_its_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, mutate, field: str, rule: str
) -> None:
    data = copy.deepcopy(sample_data())
    mutate(data)
    path = tmp_path / f"{case}.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("launchdiv: config error: "), lines[0]
    assert field in lines[0], lines[0]
    assert rule.replace(">= 0", "≥ 0") in lines[0] or rule in lines[0], lines[0]
    assert "Traceback" not in err


def test_corpus_breaks_at_least_twenty_distinct_rules() -> None:
    assert len({m[2] for m in MALFORMED}) >= 20


def test_mach_no_method_covers_is_refused_by_validate(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    # The vehicle model takes any Mach number in limits.MACH; whether a method covers it is the
    # aerodynamic methods' rule, which `validate` applies.
    from launchdiv_ros.core.aero.methods import check_mach

    data = sample_data()
    data["flight"]["mach"] = 1.0  # in the transonic band no method covers
    vehicle = vehicle_from_mapping(data)
    with pytest.raises(UnsupportedError, match="not supported"):
        check_mach(vehicle.flight.mach, "flight.mach")
    path = tmp_path / "supersonic.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    assert main(["validate", str(path)]) == 2
    assert "flight.mach = 1: not supported" in capsys.readouterr().err


def test_broken_yaml_and_missing_file_are_input_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_vehicle(str(bad))
    with pytest.raises(InputError, match="no such vehicle file"):
        load_vehicle(str(tmp_path / "absent.yaml"))


def test_config_error_message_shape() -> None:
    err = ConfigError("structure.flexural_rigidity[3]", -2e5, "must be > 0")
    assert str(err) == "structure.flexural_rigidity[3] = -200000: must be > 0"


def test_validate_json_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(SAMPLE), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["length_to_diameter"] == pytest.approx(23.0)
    assert summary["station_count"] == 10
    assert len(summary["stations"]) == 10
    assert summary["total_mass_kg"] == pytest.approx(112.4)


# --- the compare time from the vehicle (core.timing) ---------------------------------------


def test_auto_rule_gives_the_papers_15_ms_on_the_papers_vehicle() -> None:
    from launchdiv_ros.core import timing

    found = timing.resolve_timing("auto", "auto", 0.001, 462.9)
    assert found.compare_time == pytest.approx(0.015, rel=1e-12)
    assert found.end_time == pytest.approx(0.018, rel=1e-12)
    assert abs(timing.COMPARE_PERIODS - 1.1051) < 1e-4
    assert found.compare_time_rule == "1.105 × first elastic period (T1 = 0.01357 s)"
    assert found.end_time_rule == "1.2 × compare_time"
    fixed = timing.resolve_timing(0.02, "auto", 0.001, None)
    assert (fixed.compare_time, fixed.end_time) == (0.02, pytest.approx(0.024))
    assert fixed.compare_time_rule == timing.FIXED_RULE


def test_auto_times_follow_the_first_elastic_period_of_the_structure() -> None:
    from launchdiv_ros.core.modal import modal_basis

    data = sample_data()
    data["analysis"].update(compare_time="auto", end_time="auto")
    vehicle = vehicle_from_mapping(data)
    omega = modal_basis(vehicle.structure, count=vehicle.analysis.modes).frequencies[2]
    period = 2 * math.pi / omega
    a = vehicle.analysis
    assert a.compare_time == pytest.approx(0.015 / (2 * math.pi / 462.9) * period, rel=1e-12)
    assert a.end_time == pytest.approx(1.2 * a.compare_time, rel=1e-12)
    assert a.compare_time_rule.startswith("1.105 × first elastic period (T1 = 0.03637 s)")
    # Four times the rigidity: twice the frequency, half the times.
    data["structure"]["flexural_rigidity"] = [4 * v for v in data["structure"]["flexural_rigidity"]]
    stiffer = vehicle_from_mapping(data).analysis
    assert stiffer.compare_time == pytest.approx(a.compare_time / 2, rel=1e-9)
    # A fixed compare time with an auto end, and the file's own numbers untouched.
    data["analysis"].update(compare_time=0.02)
    mixed = vehicle_from_mapping(data).analysis
    assert (mixed.compare_time, mixed.compare_time_rule) == (0.02, "fixed in the vehicle file")
    assert mixed.end_time == pytest.approx(0.024)
    assert load_vehicle(str(SAMPLE)).analysis.compare_time_rule == "fixed in the vehicle file"


def test_a_file_without_times_takes_auto() -> None:
    data = sample_data()
    for key in ("compare_time", "end_time"):
        del data["analysis"][key]
    a = vehicle_from_mapping(data).analysis
    assert a.compare_time == pytest.approx(0.04019, abs=1e-5)
    assert a.end_time == pytest.approx(0.04823, abs=1e-5)
    del data["analysis"]
    assert vehicle_from_mapping(data).analysis.compare_time == pytest.approx(a.compare_time)


def test_auto_needs_an_elastic_mode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = sample_data()
    data["structure"] = {"stations": {"x": [0.5, 3.0], "mass": [40.0, 60.0],
                                      "rotary_inertia": [0.0, 0.0]},
                         "flexural_rigidity": [2.9e5]}
    data["analysis"].update(compare_time="auto", modes=2)
    path = tmp_path / "rigid.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("launchdiv: config error: analysis.compare_time = 'auto': needs a "
                          "first elastic mode"), err
    assert len(err.splitlines()) == 1


def test_aero_coupling_is_read() -> None:
    data = sample_data()
    assert vehicle_from_mapping(data).analysis.aero_coupling == "strip"  # the default
    data["analysis"]["aero_coupling"] = "panel"
    assert vehicle_from_mapping(data).analysis.aero_coupling == "panel"


def test_aero_damping_and_speed_of_sound_are_read() -> None:
    data = sample_data()
    vehicle = vehicle_from_mapping(data)
    assert vehicle.analysis.aero_damping is False and vehicle.damping_speed is None
    assert vehicle.flight.speed_of_sound == 340.294
    assert vehicle.flight.speed == pytest.approx(0.8 * 340.294)
    data["analysis"]["aero_damping"] = True
    data["flight"]["speed_of_sound"] = 295.07
    damped = vehicle_from_mapping(data)
    assert damped.analysis.aero_damping is True
    assert damped.damping_speed == pytest.approx(0.8 * 295.07)


def test_auto_compare_time_on_a_uniform_beam_is_the_rule_times_its_closed_form_period() -> None:
    """A uniform free-free beam of mass per length μ and rigidity EI, lumped on N stations: its
    first elastic frequency is (β₁L)² √(EI/(μL⁴)), β₁L = 4.730041 (closed form), so `auto` must
    give t_compare = (15 ms / T1 of the paper's vehicle) · 2π/ω₁ there. The lumped beam's period
    converges to the continuous one at O(1/N²) (measured 1.28e-3, 3.2e-4 at N = 20, 40)."""
    errors = []
    for n in (20, 40):
        data = sample_data()
        length = data["geometry"]["nose"]["length"] + sum(
            s["length"] for s in data["geometry"]["sections"])
        mu, rigidity = 20.0, 2.0e5  # kg/m, N·m²
        x = (np.arange(n) + 0.5) * length / n
        mass = np.full(n, mu * length / n)
        data["structure"] = {"stations": {"x": x.tolist(), "mass": mass.tolist(),
                                          "rotary_inertia": (mass * (length / n) ** 2
                                                             / 12).tolist()},
                             "flexural_rigidity": [rigidity] * (n - 1)}
        data["analysis"].update(compare_time="auto", end_time="auto")
        analysis = vehicle_from_mapping(data).analysis
        omega = 4.730040745**2 * math.sqrt(rigidity / (mu * length**4))
        expected = 0.015 / (2 * math.pi / 462.9) * (2 * math.pi / omega)
        errors.append(analysis.compare_time / expected - 1.0)
        assert analysis.compare_time_rule.startswith(f"1.105 × first elastic period (T1 = "
                                                     f"{2 * math.pi / omega:.3f}")
    assert 0 < errors[1] < 5e-4 and errors[0] < 2e-3
    assert math.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.1)
