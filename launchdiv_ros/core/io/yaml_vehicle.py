"""Reading a vehicle YAML file into :class:`~launchdiv_ros.core.vehicle.Vehicle`.

The file is parsed as YAML 1.2 (ruamel.yaml, safe loader) because PyYAML's YAML 1.1 resolver
reads ``3.8e6`` (no dot in the mantissa) as a string, the way engineers write rigidities.
Unknown keys are refused with the nearest valid name suggested; missing required keys are named.

A hostile file is refused before it costs anything (``docs/vehicle-config.md``, "Limits of the
file"): the path must name a regular file of at most limits.MAX_VEHICLE_FILE_BYTES (opened
without blocking, so a FIFO or a device never hangs the reader, and read no further than the
limit); its YAML event stream is walked once, without building anything, and refused at the
first scalar longer than limits.MAX_YAML_SCALAR_CHARS, nesting deeper than
limits.MAX_YAML_DEPTH, or once the document, aliases expanded, passes limits.MAX_YAML_NODES
(an alias adds the size its anchor was found to have, so a billion-laughs file is refused after
a few hundred events without being expanded).
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml as pyyaml
from ruamel.yaml import YAML
from ruamel.yaml.constructor import ConstructorError, SafeConstructor
from ruamel.yaml.error import YAMLError

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import ConfigError, InputError, printable
from launchdiv_ros.core.io.files import read_input_bytes
from launchdiv_ros.core.uncertainty import (
    DISTRIBUTION_KEYS,
    Correlation,
    Distribution,
    UncertainParameter,
    UncertaintyModel,
)
from launchdiv_ros.core.vehicle import (
    Analysis,
    Fins,
    Flight,
    Geometry,
    Nose,
    Propulsion,
    Reference,
    Section,
    Structure,
    Vehicle,
    checked_number,
)

_TOP = {"name", "reference", "geometry", "structure", "flight", "analysis", "propulsion",
        "uncertainty"}
_FINS = {"count", "root_chord", "tip_chord", "span", "sweep_length", "root_leading_edge_x",
         "thickness", "roll_deg"}


def _mapping(path: str, value: object, allowed: set[str], required: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(path or "<file>", value if value is not None else "<empty>",
                          "must be a mapping of keys to values")
    for key in value:
        if key not in allowed:
            near = difflib.get_close_matches(str(key)[:100], sorted(allowed), n=1, cutoff=0.5)
            valid = ", ".join(sorted(allowed))
            hint = f"; did you mean {near[0]!r}?" if near else f"; valid: {valid}"
            full = f"{path}.{key}" if path else str(key)
            raise ConfigError(full, "<unknown key>", f"not a valid field{hint}")
    for key in sorted(required):
        if key not in value:
            full = f"{path}.{key}" if path else key
            raise ConfigError(full, "<missing>", "is required")
    return value


def _geometry(raw: object, reference: Reference) -> Geometry:
    g = _mapping("geometry", raw, {"nose", "sections", "base", "profile", "fins"}, set())
    fins = None
    if "fins" in g:
        f = _mapping("geometry.fins", g["fins"], _FINS, _FINS - {"roll_deg"})
        fins = Fins(**{k: f[k] for k in f})
    if "profile" in g:
        for key in ("nose", "sections", "base"):
            if key in g:
                raise ConfigError(f"geometry.{key}", "<given with profile>",
                                  "give either nose + sections + base or profile, not both")
        p = _mapping("geometry.profile", g["profile"], {"x", "radius", "base"}, {"x", "radius"})
        return Geometry(profile_x=p["x"], profile_radius=p["radius"],
                        base=p.get("base", "flat"), fins=fins)
    if "nose" not in g:
        raise ConfigError("geometry.nose", "<missing>", "is required (or give geometry.profile)")
    n = _mapping("geometry.nose", g["nose"], {"shape", "length", "diameter"}, {"shape", "length"})
    nose = Nose(shape=n["shape"], length=n["length"],
                diameter=n.get("diameter", reference.diameter))
    raw_sections = g.get("sections", [])
    if not isinstance(raw_sections, list):
        raise ConfigError("geometry.sections", raw_sections, "must be a list of sections")
    limits.check_count("geometry.sections", raw_sections, limits.MAX_SECTIONS, "sections")
    sections = []
    for i, item in enumerate(raw_sections):
        s = _mapping(f"geometry.sections[{i}]", item, {"length", "aft_diameter"},
                     {"length", "aft_diameter"})
        sections.append(Section(length=s["length"], aft_diameter=s["aft_diameter"], index=i))
    return Geometry(nose=nose, sections=tuple(sections), base=g.get("base", "flat"), fins=fins)


def _structure(raw: object) -> Structure:
    s = _mapping("structure", raw, {"stations", "flexural_rigidity"},
                 {"stations", "flexural_rigidity"})
    st = _mapping("structure.stations", s["stations"],
                  {"x", "mass", "rotary_inertia", "propellant_mass", "propellant_rotary_inertia"},
                  {"x", "mass", "rotary_inertia"})
    return Structure(x=st["x"], mass=st["mass"], rotary_inertia=st["rotary_inertia"],
                     flexural_rigidity=s["flexural_rigidity"],
                     propellant_mass=st.get("propellant_mass"),
                     propellant_rotary_inertia=st.get("propellant_rotary_inertia"))


def _propulsion(raw: object) -> Propulsion:
    p = _mapping("propulsion", raw, {"burn_time", "schedule"}, {"burn_time"})
    if "schedule" not in p:
        return Propulsion(burn_time=p["burn_time"])
    table = _mapping("propulsion.schedule", p["schedule"], {"time", "propellant_fraction"},
                     {"time", "propellant_fraction"})
    return Propulsion(burn_time=p["burn_time"], schedule_time=table["time"],
                      schedule_fraction=table["propellant_fraction"])


def _lambda_values(raw: object) -> tuple[float, ...]:
    if isinstance(raw, list):
        return tuple(raw)
    sweep = _mapping("analysis.lambda_sweep", raw, {"start", "stop", "step"},
                     {"start", "stop", "step"})
    return lambda_range(sweep["start"], sweep["stop"], sweep["step"], "analysis.lambda_sweep")


def lambda_range(start: object, stop: object, step: object, path: str) -> tuple[float, ...]:
    """The λ values start, start + step, … ≤ stop (N), inclusive of stop within round-off."""
    a, b, h = (checked_number(f"{path}.{k}", v) for k, v in (("start", start), ("stop", stop),
                                                       ("step", step)))
    if h <= 0.0:
        raise ConfigError(f"{path}.step", step, "must be > 0")
    if b < a:
        raise ConfigError(f"{path}.stop", stop, f"must be ≥ start ({a:g})")
    steps = (b - a) / h  # inf for a step of 1e-320: counted before it becomes an integer
    if not steps < limits.MAX_LAMBDA_VALUES:
        raise ConfigError(f"{path}.step", step,
                          f"gives {steps + 1:.3g} λ values; at most {limits.MAX_LAMBDA_VALUES}")
    count = int(steps + 1e-9) + 1
    if count > limits.MAX_LAMBDA_VALUES:
        raise ConfigError(f"{path}.step", step,
                          f"gives {count} λ values; at most {limits.MAX_LAMBDA_VALUES}")
    return tuple(a + i * h for i in range(count))


def _analysis(raw: object) -> Analysis:
    keys = {"time_step", "end_time", "compare_time", "modes", "lambda_sweep", "alpha_study_deg",
            "aero_damping", "aero_coupling"}
    a = _mapping("analysis", raw, keys, set())
    kwargs: dict[str, Any] = {k: a[k] for k in a if k != "lambda_sweep"}
    if "lambda_sweep" in a:
        kwargs["lambda_values"] = _lambda_values(a["lambda_sweep"])
    return Analysis(**kwargs)


_PARAMETER = {"field", "scale", "shift", "per_element", "elements", "name"}


def _distribution(path: str, raw: object, mode: str, subject: str) -> Distribution:
    keys = set().union(*DISTRIBUTION_KEYS.values())
    d = _mapping(path, raw, keys, {"distribution"})
    return Distribution(kind=d["distribution"], mode=mode, path=path, subject=subject,
                        **{k: d[k] for k in d if k != "distribution"})


def _uncertainty(raw: object, file: dict[str, Any]) -> UncertaintyModel:
    """The ``uncertainty`` section, checked against the rest of the file ``file``
    (docs/vehicle-config.md)."""
    u = _mapping("uncertainty", raw, {"parameters", "correlations"}, {"parameters"})
    entries = u["parameters"]
    if not isinstance(entries, list):
        raise ConfigError("uncertainty.parameters", entries, "must be a list of parameters")
    limits.check_count("uncertainty.parameters", entries, limits.MAX_UNCERTAIN_PARAMETERS,
                       "parameters")
    parameters = []
    for i, item in enumerate(entries):
        path = f"uncertainty.parameters[{i}]"
        p = _mapping(path, item, _PARAMETER, {"field"})
        modes = [m for m in ("scale", "shift") if m in p]
        if len(modes) != 1:
            raise ConfigError(path, "<both scale and shift>" if modes else "<neither>",
                              "give one of scale (a factor) or shift (an offset in the field's "
                              "unit)")
        mode = modes[0]
        subject = p["field"] if isinstance(p["field"], str) else "the field"
        parameters.append(UncertainParameter(
            field=p["field"], mode=mode,
            distribution=_distribution(f"{path}.{mode}", p[mode], mode, str(subject)[:80]),
            per_element=p.get("per_element", False), elements=p.get("elements"),
            name=p.get("name"), index=i))
    raw_pairs = u.get("correlations", [])
    if not isinstance(raw_pairs, list):
        raise ConfigError("uncertainty.correlations", raw_pairs, "must be a list of pairs")
    limits.check_count("uncertainty.correlations", raw_pairs, limits.MAX_CORRELATIONS,
                       "correlations")
    correlations = []
    for i, item in enumerate(raw_pairs):
        c = _mapping(f"uncertainty.correlations[{i}]", item, {"between", "coefficient"},
                     {"between", "coefficient"})
        correlations.append(Correlation(between=c["between"], coefficient=c["coefficient"],
                                        index=i))
    return UncertaintyModel(parameters=tuple(parameters), correlations=tuple(correlations),
                            nominal=file)


def vehicle_from_mapping(data: object, source: str = "") -> Vehicle:
    """Build a validated Vehicle from an already parsed mapping (same schema as the YAML)."""
    top = _mapping("", data, _TOP, {"name", "reference", "geometry", "structure", "flight"})
    r = _mapping("reference", top["reference"], {"diameter", "area"}, {"diameter"})
    reference = Reference(diameter=r["diameter"], area=r.get("area"))
    geometry = _geometry(top["geometry"], reference)
    structure = _structure(top["structure"])
    f = _mapping("flight", top["flight"], {"mach", "alpha_deg", "reference_lambda",
                                           "speed_of_sound"},
                 {"mach", "alpha_deg", "reference_lambda"})
    flight = Flight(mach=f["mach"], alpha_deg=f["alpha_deg"],
                    reference_lambda=f["reference_lambda"],
                    **({"speed_of_sound": f["speed_of_sound"]} if "speed_of_sound" in f else {}))
    analysis = _analysis(top["analysis"]) if "analysis" in top else Analysis()
    propulsion = _propulsion(top["propulsion"]) if "propulsion" in top else None
    vehicle = Vehicle(name=top["name"], reference=reference, geometry=geometry,
                      structure=structure, flight=flight, analysis=analysis, source=source,
                      propulsion=propulsion)
    if "uncertainty" not in top:
        return vehicle
    # Checked once the vehicle is: a field it names exists and holds valid nominal values. The
    # model keeps its own copy of the file without the section, what each sample perturbs.
    nominal = copy.deepcopy({k: v for k, v in top.items() if k != "uncertainty"})
    return replace(vehicle, uncertainty=_uncertainty(top["uncertainty"], nominal))


class _Constructor(SafeConstructor):
    """ruamel's safe constructor, whose own failures on a malformed value (``2001-13-45``,
    ``!!int abc``, ``!!bool x`` raise ValueError or KeyError) become YAML errors at the node's
    line."""

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, KeyError, TypeError, OverflowError) as err:
            value = node.value if isinstance(node.value, str) else f"<{node.id}>"
            raise ConstructorError(None, None, f"cannot read {printable(repr(value))} "
                                   f"({type(err).__name__})", node.start_mark) from None


class _Frame:
    """An open list or mapping of the event walk: its field path, its expanded size so far
    (nodes), the depth of its deepest child and, for a mapping, the key being read."""

    __slots__ = ("anchor", "child_depth", "expect_key", "index", "key", "mapping", "path", "size")

    def __init__(self, path: str, mapping: bool, anchor: str | None) -> None:
        self.path, self.mapping, self.anchor = path, mapping, anchor
        self.size, self.child_depth, self.index = 1, 0, 0
        self.expect_key, self.key = True, ""


def _child_path(frame: _Frame | None, event: Any) -> str:
    """The dotted field path of the node ``event`` starts, inside ``frame``; advances the
    frame's position (list index, or key then value)."""
    if frame is None:
        return ""
    if not frame.mapping:
        frame.index += 1
        return f"{frame.path}[{frame.index - 1}]"
    if frame.expect_key:
        frame.expect_key = False
        name = type(event).__name__
        frame.key = (str(event.value)[:40] if name == "ScalarEvent"
                     else f"*{event.anchor}" if name == "AliasEvent" else "<key>")
        return f"{frame.path}.{frame.key}" if frame.path else frame.key
    frame.expect_key = True
    return f"{frame.path}.{frame.key}" if frame.path else frame.key


def check_yaml_events(events: Iterable[Any]) -> None:
    """Walk a YAML event stream (ruamel's or PyYAML's: the same event names) and refuse, as a
    ConfigError naming the field, the first scalar longer than limits.MAX_YAML_SCALAR_CHARS,
    nesting deeper than limits.MAX_YAML_DEPTH, or a document whose expanded size (aliases
    counted as the nodes they stand for) passes limits.MAX_YAML_NODES. Nothing is built: the
    cost is one step per event, whatever an alias would expand to."""
    stack: list[_Frame] = []
    anchored: dict[str, tuple[int, int]] = {}  # anchor -> (expanded nodes, depth)
    total = 0
    for event in events:
        name = type(event).__name__
        if name in ("SequenceEndEvent", "MappingEndEvent"):
            done = stack.pop()
            depth = done.child_depth + 1
            if done.anchor is not None:
                anchored[done.anchor] = (done.size, depth)
            if stack:
                stack[-1].size += done.size
                stack[-1].child_depth = max(stack[-1].child_depth, depth)
            continue
        if name not in ("ScalarEvent", "AliasEvent", "SequenceStartEvent", "MappingStartEvent"):
            continue
        path = _child_path(stack[-1] if stack else None, event) or "<file>"
        if name in ("SequenceStartEvent", "MappingStartEvent"):
            stack.append(_Frame(path if path != "<file>" else "", name == "MappingStartEvent",
                                event.anchor))
            size, depth, shown = 0, 1, "<list or mapping>"
            total += 1
        elif name == "ScalarEvent":
            if len(event.value) > limits.MAX_YAML_SCALAR_CHARS:
                raise ConfigError(path, f"<scalar of {len(event.value)} characters>",
                                  f"at most {limits.MAX_YAML_SCALAR_CHARS} characters")
            size, depth, shown = 1, 0, "<scalar>"
            if event.anchor is not None:
                anchored[event.anchor] = (1, 0)
        else:  # an alias stands for its anchor's whole node, counted without expanding it
            size, depth = anchored.get(event.anchor, (1, 0))
            shown = f"<alias *{printable(str(event.anchor), 20)} of {size} nodes>"
        levels = len(stack) + (0 if name.endswith("StartEvent") else depth)
        if levels > limits.MAX_YAML_DEPTH:
            raise ConfigError(path, f"<nesting of {levels} levels>",
                              f"at most {limits.MAX_YAML_DEPTH} levels of lists and mappings")
        total += size
        if total > limits.MAX_YAML_NODES:
            raise ConfigError(path, shown, f"the document expands to more than "
                              f"{limits.MAX_YAML_NODES} YAML nodes (aliases counted as what "
                              "they repeat); a vehicle needs far fewer")
        if size and stack and not (name.endswith("StartEvent")):
            stack[-1].size += size
            stack[-1].child_depth = max(stack[-1].child_depth, depth)


def _check_yaml_shape(text: str) -> None:
    """check_yaml_events on ``text``: with libyaml's parser (PyYAML's C extension) when it is
    there, ~20 times faster than the pure-Python one; where libyaml refuses the text, ruamel's
    own parser decides (its error message is the one shown)."""
    if getattr(pyyaml, "__with_libyaml__", False):
        try:
            check_yaml_events(pyyaml.parse(text, Loader=pyyaml.CSafeLoader))
            return
        except (pyyaml.YAMLError, UnicodeError):  # a lone surrogate: libyaml takes UTF-8 only
            pass
    check_yaml_events(YAML(typ="safe", pure=True).parse(text))


def parse_yaml_text(text: str, source: str = "<string>") -> object:
    """Parse YAML 1.2 text to plain Python data; a syntax error, a value ruamel cannot build and
    a document past the limits of :func:`check_yaml_events` are InputErrors."""
    try:
        _check_yaml_shape(text)
        loader = YAML(typ="safe", pure=True)
        loader.Constructor = _Constructor
        return loader.load(text)
    except YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f": line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or (str(err).splitlines() or ["?"])[0]
        raise InputError(f"{printable(source, 200)}{where}: not valid YAML: "
                         f"{printable(problem, 200)}") from None


def read_vehicle_bytes(path: str | Path) -> bytes:
    """The bytes of the vehicle file ``path``, refused (InputError naming the file) unless it is
    a regular file of at most limits.MAX_VEHICLE_FILE_BYTES (see
    :func:`launchdiv_ros.core.io.files.read_input_bytes`)."""
    return read_input_bytes(path, limits.MAX_VEHICLE_FILE_BYTES, "vehicle file")


def read_vehicle_text(path: str | Path) -> str:
    """The vehicle file ``path`` (see :func:`read_vehicle_bytes`) as UTF-8 text."""
    data = read_vehicle_bytes(path)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{printable(str(path), 200)}: not UTF-8 text (byte {err.start} is "
                         f"{data[err.start]:#04x}); a vehicle file is UTF-8 YAML") from None


def read_vehicle_file(path: str | Path) -> Vehicle:
    """Read, parse and validate a vehicle YAML file."""
    return vehicle_from_mapping(parse_yaml_text(read_vehicle_text(path), str(path)),
                                source=str(Path(path)))
