"""The vehicle file's uncertainty section: its validation (one line naming the field), the
distributions and the per-sample draws (core.uncertainty), and how a draw changes a vehicle
(core.perturbation)."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.special
import scipy.stats

from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.core.io import parse_yaml_text, vehicle_from_mapping
from launchdiv_ros.core.io.yaml_vehicle import read_vehicle_text
from launchdiv_ros.core.loads import StationLoads
from launchdiv_ros.core.perturbation import perturbed_loads, perturbed_mapping, target
from launchdiv_ros.core.uncertainty import Distribution

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "config" / "sample_vehicle.yaml"

BRIEF = """
uncertainty:
  parameters:
    - field: structure.flexural_rigidity      # the whole array times one drawn factor
      scale: {distribution: normal, sigma: 0.05}
    - field: structure.stations.mass
      scale: {distribution: uniform, low: 0.97, high: 1.03}
      per_element: true                        # an independent factor for each element
"""


def nominal() -> dict[str, Any]:
    data = parse_yaml_text(read_vehicle_text(SAMPLE))
    assert isinstance(data, dict)
    data.pop("uncertainty", None)
    return data


def with_section(section: object) -> dict[str, Any]:
    data = nominal()
    data["uncertainty"] = section
    return data


def test_the_form_of_the_brief_reads() -> None:
    data = nominal()
    data.update(parse_yaml_text(BRIEF))  # type: ignore[arg-type]
    model = vehicle_from_mapping(data).uncertainty
    assert model is not None
    assert model.names == ("structure.flexural_rigidity",
                           *(f"structure.stations.mass[{i}]" for i in range(14)))
    assert model.stages == {"structure"}
    values = model.draw(3, 0)
    assert values.shape == (15,) and np.all((values[1:] >= 0.97) & (values[1:] <= 1.03))


def test_the_sample_vehicle_carries_an_uncertainty_section() -> None:
    from launchdiv_ros.core.io import load_vehicle

    model = load_vehicle(str(SAMPLE)).uncertainty
    assert model is not None
    assert {"motor_case_EI", "coupler_EI[2]", "propellant_density", "loads.cn_alpha",
            "flight.reference_lambda"} <= set(
        model.names)
    assert model.stages == {"structure", "loads", "flight"}  # no panel solve per sample
    assert model.cholesky is not None and len(model.correlated) == 2


def test_draws_depend_on_the_seed_and_the_index_only() -> None:
    from launchdiv_ros.core.io import load_vehicle

    model = load_vehicle(str(SAMPLE)).uncertainty
    assert model is not None
    forward = [model.draw(11, k) for k in range(6)]
    backward = [model.draw(11, k) for k in reversed(range(6))][::-1]
    assert all(np.array_equal(a, b) for a, b in zip(forward, backward, strict=True))
    assert not np.array_equal(model.draw(11, 0), model.draw(12, 0))
    # Sample k's generator is the k-th child of SeedSequence(seed).spawn, drawn alone.
    child = np.random.SeedSequence(11).spawn(6)[4]
    z = np.random.Generator(np.random.PCG64(child)).standard_normal(len(model.inputs))
    members = list(model.correlated)
    z[members] = model.cholesky @ z[members]  # type: ignore[operator]
    assert np.allclose(model.standard_normals(11, 4), z, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("spec", "mean", "std"), [
    (Distribution("normal", sigma=0.05), 1.0, 0.05),
    (Distribution("normal", mode="shift", mean=0.1, sigma=0.2), 0.1, 0.2),
    (Distribution("uniform", low=0.9, high=1.3), 1.1, 0.4 / math.sqrt(12.0)),
    (Distribution("lognormal", sigma=0.1),
     math.exp(0.1**2 / 2), math.sqrt((math.exp(0.01) - 1) * math.exp(0.01))),
])
def test_each_distribution_has_its_moments(spec: Distribution, mean: float, std: float) -> None:
    z = np.random.default_rng(5).standard_normal(200_000)
    values = spec.from_standard_normal(z)
    assert abs(values.mean() - mean) < 4 * std / math.sqrt(z.size)
    assert values.std() == pytest.approx(std, rel=0.01)


def test_a_truncated_normal_stays_in_its_bounds_and_follows_scipy() -> None:
    spec = Distribution("normal", mode="shift", sigma=0.02, low=-0.01, high=0.05)
    z = np.random.default_rng(1).standard_normal(100_000)
    values = spec.from_standard_normal(z)
    assert values.min() >= -0.01 and values.max() <= 0.05
    reference = scipy.stats.truncnorm(-0.5, 2.5, loc=0.0, scale=0.02)
    assert values.mean() == pytest.approx(reference.mean(), rel=0.01)
    assert values.std() == pytest.approx(reference.std(), rel=0.01)
    upper = Distribution("normal", mode="shift", sigma=1.0, low=3.0, high=4.0)  # the far tail
    tail = upper.from_standard_normal(z)
    assert tail.min() >= 3.0 and tail.max() <= 4.0
    assert tail.mean() == pytest.approx(scipy.stats.truncnorm(3.0, 4.0).mean(), rel=1e-3)


def test_correlated_inputs_follow_their_coefficient() -> None:
    section = {"parameters": [
        {"field": "loads.cn_alpha", "scale": {"distribution": "normal", "sigma": 0.05}},
        {"field": "loads.x_cp", "shift": {"distribution": "normal", "sigma": 0.02}},
        {"field": "flight.reference_lambda", "scale": {"distribution": "lognormal",
                                                       "sigma": 0.1}}],
        "correlations": [{"between": ["loads.cn_alpha", "loads.x_cp"], "coefficient": -0.6}]}
    model = vehicle_from_mapping(with_section(section)).uncertainty
    assert model is not None
    draws = np.array([model.draw(0, k) for k in range(4000)])
    assert np.corrcoef(draws[:, 0], draws[:, 1])[0, 1] == pytest.approx(-0.6, abs=0.04)
    assert abs(np.corrcoef(draws[:, 0], draws[:, 2])[0, 1]) < 0.05


def _parameter(**entry: object) -> dict[str, object]:
    return {"parameters": [entry]}


NORMAL = {"distribution": "normal", "sigma": 0.05}
BAD = [
    # (section, the field named, the rule)
    (_parameter(field="structure.flexural_rigidity",
                scale={"distribution": "normal", "sigma": -0.05}),
     "uncertainty.parameters[0].scale.sigma", "must be > 0 (scale of structure.flexural_rigidity)"),
    (_parameter(field="structure.stations.mass", scale={"distribution": "normal", "sigma": 0.2}),
     "uncertainty.parameters[0].scale.sigma", "a scale factor must stay > 0"),
    (_parameter(field="structure.stations.mass", scale={"distribution": "gauss", "sigma": 0.1}),
     "uncertainty.parameters[0].scale.distribution", "must be one of normal, uniform"),
    (_parameter(field="structure.stations.mass",
                scale={"distribution": "uniform", "low": 1.1, "high": 0.9}),
     "uncertainty.parameters[0].scale.high", "must be > low"),
    (_parameter(field="structure.stations.mass",
                scale={"distribution": "uniform", "low": 0.9, "high": 1.1, "sigma": 0.1}),
     "uncertainty.parameters[0].scale.sigma", "is not a key of a uniform distribution"),
    (_parameter(field="structure.stations.mass", scale={"distribution": "uniform", "low": 0.9}),
     "uncertainty.parameters[0].scale.high", "is required"),
    (_parameter(field="structure.stations.mass", scale={"distribution": "uniform", "low": -0.1,
                                                        "high": 1.0}),
     "uncertainty.parameters[0].scale.low", "a scale factor stays positive"),
    (_parameter(field="loads.x_cp", shift={"distribution": "lognormal", "sigma": 0.1}),
     "uncertainty.parameters[0].shift.distribution", "a lognormal draws a positive factor"),
    (_parameter(field="flight.mach", shift={"distribution": "normal", "sigma": 0.01,
                                            "low": 0.5, "high": 0.51}),
     "uncertainty.parameters[0].shift.low", "keeps less than"),
    (_parameter(field="structure.flexural_rigidty", scale=NORMAL),
     "uncertainty.parameters[0].field", "did you mean 'structure.flexural_rigidity'?"),
    (_parameter(field="flight.alpha_deg", scale=NORMAL),
     "uncertainty.parameters[0].field", "does not depend on the gust angle"),
    (_parameter(field="reference.diameter", scale=NORMAL),
     "uncertainty.parameters[0].field", "a reference quantity is a definition"),
    (_parameter(field="loads.x_cp", scale=NORMAL),
     "uncertainty.parameters[0].field", "takes only shift"),
    (_parameter(field="geometry.nose.diameter", scale=NORMAL),
     "uncertainty.parameters[0].field", "is not given in the vehicle file"),
    (_parameter(field="geometry.nose.shape", scale=NORMAL),
     "uncertainty.parameters[0].field", "cannot be uncertain"),
    (_parameter(field="flight.mach", scale=NORMAL, per_element=True),
     "uncertainty.parameters[0].field", "is one number"),
    (_parameter(field="structure.flexural_rigidity", scale=NORMAL, elements=[2, 13]),
     "uncertainty.parameters[0].elements[1]", "must be < 13"),
    (_parameter(field="structure.flexural_rigidity", scale=NORMAL, elements=[2, 2]),
     "uncertainty.parameters[0].elements", "must not repeat an index"),
    (_parameter(field="structure.flexural_rigidity", scale=NORMAL, shift=NORMAL),
     "uncertainty.parameters[0]", "give one of scale"),
    (_parameter(field="structure.flexural_rigidity", scael=NORMAL),
     "uncertainty.parameters[0].scael", "did you mean 'scale'?"),
    ({"parameters": [{"field": "loads.cn_alpha", "scale": NORMAL},
                     {"field": "loads.cn_alpha", "scale": NORMAL}]},
     "uncertainty.parameters[1].name", "is already the name of an input"),
    ({"parameters": [{"field": "loads.cn_alpha", "scale": NORMAL}],
      "correlations": [{"between": ["loads.cn_alpha", "loads.x_cp"], "coefficient": 0.5}]},
     "uncertainty.correlations[0].between", "is not the name of an input"),
    ({"parameters": [{"field": "loads.cn_alpha", "scale": NORMAL},
                     {"field": "loads.x_cp", "shift": NORMAL}],
      "correlations": [{"between": ["loads.cn_alpha", "loads.x_cp"], "coefficient": 1.0}]},
     "uncertainty.correlations[0].coefficient", "strictly between -1 and 1"),
    ({"parameters": [{"field": "loads.cn_alpha", "scale": NORMAL},
                     {"field": "loads.x_cp", "shift": NORMAL},
                     {"field": "flight.mach", "shift": NORMAL}],
      "correlations": [{"between": ["loads.cn_alpha", "loads.x_cp"], "coefficient": 0.9},
                       {"between": ["loads.cn_alpha", "flight.mach"], "coefficient": 0.9},
                       {"between": ["loads.x_cp", "flight.mach"], "coefficient": -0.9}]},
     "uncertainty.correlations", "not positive definite"),
    ({"parameters": []}, "uncertainty.parameters", "needs at least one parameter"),
    ({"parameter": []}, "uncertainty.parameter", "did you mean 'parameters'?"),
]


@pytest.mark.parametrize(("section", "field", "rule"), BAD, ids=[f"{c[1]}:{c[2][:24]}"
                                                                 for c in BAD])
def test_a_bad_section_is_refused_naming_the_field(section: object, field: str,
                                                   rule: str) -> None:
    with pytest.raises(ConfigError) as caught:
        vehicle_from_mapping(with_section(section))
    assert caught.value.field == field, str(caught.value)
    assert rule in str(caught.value)
    assert "\n" not in str(caught.value)


def test_a_scale_multiplies_and_a_shift_adds_in_the_order_given() -> None:
    base = nominal()
    changes = [(target("structure.flexural_rigidity", "scale", None), 1.1),
               (target("structure.flexural_rigidity", "scale", (2,)), 0.5),
               (target("structure.stations.mass", "shift", (0, 9)), 0.25),
               (target("flight.mach", "shift", None), -0.05),
               (target("geometry.fins.span", "scale", None), 1.2),
               (target("loads.cn_alpha", "scale", None), 2.0)]
    before = copy.deepcopy(base)
    mapping = perturbed_mapping(base, changes)
    assert base == before  # the nominal is never changed in place
    ei = np.array(before["structure"]["flexural_rigidity"], dtype=float) * 1.1
    ei[2] *= 0.5
    assert mapping["structure"]["flexural_rigidity"] == ei.tolist()
    mass = np.array(before["structure"]["stations"]["mass"], dtype=float)
    mass[[0, 9]] += 0.25
    assert mapping["structure"]["stations"]["mass"] == mass.tolist()
    assert mapping["flight"]["mach"] == pytest.approx(before["flight"]["mach"] - 0.05, abs=1e-15)
    assert mapping["geometry"]["fins"]["span"] == pytest.approx(
        before["geometry"]["fins"]["span"] * 1.2, abs=1e-15)
    assert "loads" not in mapping  # applied to the station loads, not to the file


def test_the_loads_fields_scale_the_slopes_and_move_the_centre_of_pressure() -> None:
    x = np.linspace(0.2, 3.4, 6)
    loads = StationLoads(x, np.array([0.5, 0.3, 0.0, 0.1, 0.2, 4.0]),
                         np.array([0.02, -0.01, 0.0, 0.0, 0.01, -0.3]), 0.02, 0.16)
    scaled = perturbed_loads(loads, [(target("loads.cn_alpha", "scale", None), 1.3)])
    assert scaled.total_cn_alpha == pytest.approx(1.3 * loads.total_cn_alpha, rel=1e-14)
    assert scaled.x_cp == pytest.approx(loads.x_cp, rel=1e-14)
    moved = perturbed_loads(scaled, [(target("loads.x_cp", "shift", None), 0.07)])
    assert moved.x_cp == pytest.approx(loads.x_cp + 0.07, rel=1e-13)
    assert moved.total_cn_alpha == scaled.total_cn_alpha
    assert perturbed_loads(loads, []) is loads


def test_the_lognormal_median_and_the_normal_tail_rule() -> None:
    assert Distribution("lognormal", sigma=0.2).from_standard_normal(np.zeros(1))[0] == 1.0
    # mean − 6σ > 0 is the rule of an untruncated normal scale: Φ(−6) ≈ 1e-9 of the factors ≤ 0.
    assert scipy.special.ndtr(-6.0) < 1e-8
    Distribution("normal", sigma=0.16)
    with pytest.raises(ConfigError):
        Distribution("normal", sigma=0.17)
    Distribution("normal", sigma=0.5, low=0.1)  # a truncation above 0 lifts the rule


def test_a_section_at_its_limits_passes_the_file_walk() -> None:
    # 100 parameters, each naming ten elements and a distribution of five keys, and 200
    # correlations: the YAML node cap (limits.MAX_YAML_NODES) leaves room for them.
    from launchdiv_ros.core import limits

    lines = ["uncertainty:", "  parameters:"]
    for i in range(limits.MAX_UNCERTAIN_PARAMETERS):
        lines += [f"    - {{field: structure.stations.mass, name: p{i}, per_element: false,",
                  "       elements: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9],",
                  "       scale: {distribution: normal, mean: 1.0, sigma: 0.01, low: 0.5, "
                  "high: 1.5}}"]
    lines.append("  correlations:")
    pairs = [(i, i + 1 + k) for k in range(3) for i in range(99 - k)][:limits.MAX_CORRELATIONS]
    lines += [f"    - {{between: [p{i}, p{j}], coefficient: 0.001}}" for i, j in pairs]
    text = read_vehicle_text(SAMPLE)
    text = text[:text.index("\nuncertainty:")] + "\n" + "\n".join(lines) + "\n"
    model = vehicle_from_mapping(parse_yaml_text(text)).uncertainty
    assert model is not None and len(model.inputs) == 100
    assert len(model.correlations) == limits.MAX_CORRELATIONS


def test_a_propellant_factor_moves_the_station_totals_by_the_same_kilograms() -> None:
    data = nominal()
    stations = data["structure"]["stations"]
    factor = 1.04
    where = target("structure.stations.propellant_mass", "scale", None)
    drawn = perturbed_mapping(data, [(where, factor)])["structure"]["stations"]
    for key, own in (("mass", "propellant_mass"), ("rotary_inertia", "propellant_rotary_inertia")):
        added = np.array(drawn[key]) - np.array(stations[key])
        np.testing.assert_allclose(added, (factor - 1.0) * np.array(stations[own]),
                                   rtol=0, atol=1e-14)
        np.testing.assert_allclose(drawn[own], factor * np.array(stations[own]), rtol=1e-15)
    # burnt out, the drawn vehicle is the nominal one: only the propellant was drawn
    nominal_dry = vehicle_from_mapping(data).structure.burnt_out
    drawn_dry = vehicle_from_mapping(perturbed_mapping(data, [(where, factor)])).structure.burnt_out
    np.testing.assert_allclose(drawn_dry.mass, nominal_dry.mass, rtol=0, atol=1e-12)
    np.testing.assert_allclose(drawn_dry.rotary_inertia, nominal_dry.rotary_inertia, rtol=0,
                               atol=1e-14)
