"""Which values of a vehicle a Monte Carlo study may draw, and how one draw is applied.

A field is named by its dotted path in the vehicle file (``docs/vehicle-config.md``), a list
index in brackets where the file has a list of mappings (``geometry.sections[0].length``), so a
new field of the file becomes uncertain by one :class:`FieldRule` here. The propellant
(``structure.stations.propellant_mass``, a density or a loading) scales with the station totals
that include it: a factor f adds (f − 1)·m_p to the station mass and (f − 1)·J_p to its rotary
inertia, so the burnt-out structure is the drawn vehicle's own. Two fields are not in the
file but computed from it: ``loads.cn_alpha`` (a factor on every station's load slopes, C_Nα,j
and C_mα,j together, so the centre of pressure stays) and ``loads.x_cp`` (every segment's normal
force moved aft by δ m: a moment −δ·C_Nα,j/d_ref added at its station, which moves the centre of
pressure by exactly δ and leaves C_Nα).

A draw either scales the nominal value (``scale``: nominal × factor, dimensionless) or shifts it
(``shift``: nominal + offset, in the field's unit). Each rule's stage says what a sample must
recompute when the field is drawn, the expensive part of a sample:

- ``structure``: the modal basis (TMM, milliseconds);
- ``aero``: the panel solve (a new mesh and influence matrix, a second or more);
- ``loads``: a change of the station loads (the shared panel solution's or the sample's);
- ``flight``: nothing but the margin's reference (``reference_lambda``) or the damping speed.

A sample's vehicle is rebuilt from the perturbed file mapping by the same reader as every
command (core.io), so every rule of the file holds for every sample.
"""

from __future__ import annotations

import copy
import difflib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.core.loads import StationLoads

STRUCTURE, AERO, LOADS, FLIGHT = "structure", "aero", "loads", "flight"
STAGES = (STRUCTURE, AERO, LOADS, FLIGHT)
SCALE, SHIFT = "scale", "shift"
MODES = (SCALE, SHIFT)


@dataclass(frozen=True)
class FieldRule:
    """A family of fields that may be drawn: ``pattern`` (a regular expression on the dotted
    path), the ``stage`` a draw makes a sample recompute, the allowed ``modes`` (scale, shift),
    the ``unit`` of a shift, and whether the value is read from the file (``in_file``) or is
    one of the computed ``loads.*`` fields."""

    pattern: str
    stage: str
    modes: tuple[str, ...]
    unit: str
    meaning: str
    in_file: bool = True

    def matches(self, path: str) -> bool:
        return re.fullmatch(self.pattern, path) is not None


FIN_LENGTHS = ("root_chord", "tip_chord", "span", "sweep_length", "root_leading_edge_x",
               "thickness")

FIELD_RULES: tuple[FieldRule, ...] = (
    FieldRule(r"structure\.flexural_rigidity", STRUCTURE, MODES, "N·m²", "EI of each span"),
    FieldRule(r"structure\.stations\.mass", STRUCTURE, MODES, "kg", "the station masses"),
    FieldRule(r"structure\.stations\.rotary_inertia", STRUCTURE, MODES, "kg·m²",
              "the station rotary inertias"),
    FieldRule(r"structure\.stations\.propellant_mass", STRUCTURE, (SCALE,), "",
              "the propellant of each station (its mass and rotary inertia, and the station's "
              "totals that include them)"),
    FieldRule(r"geometry\.fins\.(" + "|".join(FIN_LENGTHS) + ")", AERO, MODES, "m",
              "a fin dimension"),
    FieldRule(r"geometry\.nose\.(length|diameter)", AERO, MODES, "m", "the nose"),
    FieldRule(r"geometry\.sections\[\d+\]\.(length|aft_diameter)", AERO, MODES, "m",
              "a body section"),
    FieldRule(r"geometry\.profile\.radius", AERO, MODES, "m", "the explicit outline's radii"),
    FieldRule(r"flight\.mach", AERO, MODES, "", "the flight Mach number (the panel solve)"),
    FieldRule(r"flight\.reference_lambda", FLIGHT, MODES, "N",
              "the operating λ = q∞·A_ref (scaling it scales the dynamic pressure q∞)"),
    FieldRule(r"flight\.speed_of_sound", FLIGHT, MODES, "m/s",
              "the speed of sound (the aerodynamic damping's flight speed)"),
    FieldRule(r"loads\.cn_alpha", LOADS, (SCALE,), "",
              "every station's C_Nα,j and C_mα,j by one factor", in_file=False),
    FieldRule(r"loads\.x_cp", LOADS, (SHIFT,), "m",
              "the centre of pressure moved aft by δ m", in_file=False),
)

# Fields a reader may try that cannot be uncertain, and why (the message says so).
REFUSED: dict[str, str] = {
    "name": "the vehicle's name is not a quantity",
    "reference": "a reference quantity is a definition of the coefficients, not a measurement",
    "analysis": "an analysis setting is a choice of the method, not a property of the vehicle",
    "flight.alpha_deg": "the verdict does not depend on the gust angle (the response is linear "
                        "in α0)",
    "structure.stations.x": "the station positions are the model's discretisation (the loads "
                            "and the modes are tied to them)",
    "geometry.fins.count": "the number of fins is an integer",
    "geometry.nose.shape": "the nose shape is a choice of contour, not a number",
    "geometry.base": "the base is a choice (flat or closed), not a number",
    "geometry.profile.base": "the base is a choice (flat or closed), not a number",
    "geometry.fins.roll_deg": "the panel solver needs a fin set symmetric about the pitch plane",
    "geometry.profile.x": "the outline's stations are its discretisation",
}

# The examples a misspelt field is compared with for "did you mean".
KNOWN_FIELDS = ("structure.flexural_rigidity", "structure.stations.mass",
                "structure.stations.rotary_inertia", "structure.stations.propellant_mass",
                *(f"geometry.fins.{name}" for name in FIN_LENGTHS),
                "geometry.nose.length", "geometry.nose.diameter", "geometry.sections[0].length",
                "geometry.sections[0].aft_diameter", "geometry.profile.radius", "flight.mach",
                "flight.reference_lambda", "flight.speed_of_sound", "loads.cn_alpha",
                "loads.x_cp")

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d{1,6}\])*)")


def rule_for(path: str) -> FieldRule | None:
    """The rule of the dotted ``path``, or None when it may not be drawn."""
    return next((rule for rule in FIELD_RULES if rule.matches(path)), None)


def why_not(path: str) -> str:
    """The one-line reason ``path`` cannot be drawn, with the nearest field that can."""
    for prefix, reason in REFUSED.items():
        if path == prefix or path.startswith(prefix + ".") or path.startswith(prefix + "["):
            return f"cannot be uncertain: {reason}"
    near = difflib.get_close_matches(path[:100], KNOWN_FIELDS, n=1, cutoff=0.6)
    hint = f"; did you mean {near[0]!r}?" if near else (
        "; docs/vehicle-config.md lists the fields that can (structure., geometry., flight., "
        "loads.)")
    return f"not a field that can be uncertain{hint}"


def path_tokens(path: str) -> tuple[str | int, ...] | None:
    """``geometry.sections[0].length`` as ("geometry", "sections", 0, "length"); None when the
    text is not a dotted path of names and list indices."""
    tokens: list[str | int] = []
    for part in path.split("."):
        found = _PART.fullmatch(part)
        if found is None:
            return None
        tokens.append(found.group(1))
        tokens += [int(i) for i in re.findall(r"\[(\d+)\]", found.group(2))]
    return tuple(tokens)


def nominal_value(nominal: Mapping[str, Any], tokens: Sequence[str | int]) -> object:
    """The value at ``tokens`` in the file mapping; KeyError when the file does not give it."""
    value: Any = nominal
    for token in tokens:
        if isinstance(token, int):
            if not isinstance(value, list) or token >= len(value):
                raise KeyError(token)
        elif not isinstance(value, Mapping) or token not in value:
            raise KeyError(token)
        value = value[token]
    return value


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Target:
    """What one drawn number changes: the dotted ``path`` (its ``tokens`` in the file mapping),
    ``mode`` (scale or shift), ``elements`` (the list indices it applies to, None for a number
    or the whole list) and the rule's ``stage`` and ``in_file``."""

    path: str
    tokens: tuple[str | int, ...]
    mode: str
    elements: tuple[int, ...] | None
    stage: str
    in_file: bool


def check_target(path_field: str, path: str, mode: str, nominal: Mapping[str, Any],
                 elements: Sequence[int] | None) -> int | None:
    """Check that ``path`` may be drawn in ``mode`` against the file mapping ``nominal``; the
    length of its list (None for a number or a computed field). ConfigError naming
    ``path_field`` (the parameter's ``field`` key) otherwise; ``elements`` must index the list."""
    tokens = path_tokens(path) if isinstance(path, str) else None
    if tokens is None:
        raise ConfigError(path_field, path, "must be a dotted field of the vehicle file, e.g. "
                                            "structure.flexural_rigidity")
    rule = rule_for(path)
    if rule is None:
        raise ConfigError(path_field, path, why_not(path))
    if mode not in rule.modes:
        raise ConfigError(path_field, path, f"takes only {' or '.join(rule.modes)} (it is "
                                            f"{rule.meaning})")
    if not rule.in_file:
        if elements is not None:
            raise ConfigError(path_field, path, "is one number: elements and per_element "
                                                "apply to lists")
        return None
    try:
        value = nominal_value(nominal, tokens)
    except KeyError:
        raise ConfigError(path_field, path, "is not given in the vehicle file (give its "
                                            "nominal value there to draw it)") from None
    if isinstance(value, list) and value and all(_is_number(v) for v in value):
        return len(value)
    if _is_number(value):
        if elements is not None:
            raise ConfigError(path_field, path, "is one number: elements and per_element "
                                                "apply to lists")
        return None
    raise ConfigError(path_field, path, "must name a number or a list of numbers of the "
                                        "vehicle file")


def target(path: str, mode: str, elements: Sequence[int] | None) -> Target:
    """The :class:`Target` of an already checked ``path`` (see :func:`check_target`)."""
    rule = rule_for(path)
    tokens = path_tokens(path)
    assert rule is not None and tokens is not None
    return Target(path, tokens, mode, None if elements is None else tuple(elements), rule.stage,
                  rule.in_file)


def _changed(value: float, mode: str, drawn: float) -> float:
    return float(value) * drawn if mode == SCALE else float(value) + drawn


def perturbed_mapping(nominal: Mapping[str, Any],
                      draws: Sequence[tuple[Target, float]]) -> dict[str, Any]:
    """A copy of the file mapping ``nominal`` with every file field of ``draws`` changed, in the
    order given (scales multiply, shifts add); ``loads.*`` targets are left to
    :func:`perturbed_loads`."""
    mapping: dict[str, Any] = copy.deepcopy(dict(nominal))
    for where, drawn in draws:
        if not where.in_file:
            continue
        parent: Any = mapping
        for token in where.tokens[:-1]:
            parent = parent[token]
        last = where.tokens[-1]
        value = parent[last]
        if where.path == PROPELLANT_MASS:
            _scale_propellant(parent, where.elements, drawn)
        elif isinstance(value, list):
            chosen = range(len(value)) if where.elements is None else where.elements
            for i in chosen:
                value[i] = _changed(value[i], where.mode, drawn)
        else:
            parent[last] = _changed(value, where.mode, drawn)
    return mapping


PROPELLANT_MASS = "structure.stations.propellant_mass"


def _scale_propellant(stations: dict[str, Any], elements: tuple[int, ...] | None,
                      factor: float) -> None:
    """Scale the propellant of ``stations`` (the file's ``structure.stations`` mapping) by
    ``factor`` at ``elements`` (all when None), the station mass and rotary inertia, which
    include it, by the same kilograms and kg·m²."""
    mass, propellant = stations["mass"], stations["propellant_mass"]
    inertia = stations.get("rotary_inertia")
    propellant_inertia = stations.get("propellant_rotary_inertia")
    for i in range(len(propellant)) if elements is None else elements:
        mass[i] = float(mass[i]) + (factor - 1.0) * float(propellant[i])
        propellant[i] = float(propellant[i]) * factor
        if inertia is not None and propellant_inertia is not None:
            inertia[i] = float(inertia[i]) + (factor - 1.0) * float(propellant_inertia[i])
            propellant_inertia[i] = float(propellant_inertia[i]) * factor


def perturbed_loads(loads: StationLoads, draws: Sequence[tuple[Target, float]]) -> StationLoads:
    """``loads`` with the ``loads.*`` draws applied in order: ``loads.cn_alpha`` scales C_Nα,j and
    C_mα,j; ``loads.x_cp`` (m, aft +) adds −δ·C_Nα,j/d_ref to C_mα,j (docstring of the module);
    ``loads`` itself when no draw is a loads field."""
    changes = [(where, drawn) for where, drawn in draws if where.stage == LOADS]
    if not changes:
        return loads
    cn = np.array(loads.cn_alpha, dtype=float)
    cm = np.array(loads.cm_alpha, dtype=float)
    for where, drawn in changes:
        if where.path == "loads.cn_alpha":
            cn, cm = cn * drawn, cm * drawn
        else:  # loads.x_cp
            cm = cm - cn * (drawn / loads.reference_length)
    return replace(loads, cn_alpha=cn, cm_alpha=cm)
