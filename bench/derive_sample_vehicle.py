"""Derive the sample vehicle (config/sample_vehicle.yaml) and its motor (config/sample_motor.eng)
from their components, and check the committed files against the derivation.

Run: ``.venv/bin/python bench/derive_sample_vehicle.py`` prints every component, the stations,
the span rigidities and the motor's ballistics, and exits 1 when a committed number differs
from the derivation by more than its written precision.

The vehicle: a single-stage, fin-stabilised, solid-propellant sounding rocket of 200 mm
diameter and 4.00 m length (L/D = 20) carrying a 40 kg payload; the numbers are
representative, chosen so that each can be traced to a material, a wall thickness or a
component mass below. Every length in m, mass in kg, inertia in kg·m², rigidity in N·m².
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from launchdiv_ros.core.geometry import nose_radius  # noqa: E402

VEHICLE = ROOT / "config" / "sample_vehicle.yaml"
MOTOR = ROOT / "config" / "sample_motor.eng"

# --- the outer shape ---------------------------------------------------------------------------
DIAMETER = 0.200
RADIUS = DIAMETER / 2.0
NOSE_LENGTH = 0.75  # tangent ogive, 3.75 calibres
LENGTH = 4.00
# --- materials and walls (handbook values) -----------------------------------------------------
GLASS_EPOXY = {"E": 20e9, "rho": 1900.0}  # quasi-isotropic E-glass/epoxy laminate, axial E
AL_6061_T6 = {"E": 68.9e9, "rho": 2700.0}
AL_7075_T6 = {"E": 71.7e9, "rho": 2810.0}
EPDM = {"rho": 1150.0}
WALL = 0.003  # nose shell, payload tube and motor case
INSULATION = 0.003  # EPDM insulation and liner inside the case
# A bolted radial coupler carries bending with less stiffness than the continuous tube: 60 % over
# 5 cm at each joint (measured joints: 40 to 80 %).
JOINT_STIFFNESS, JOINT_LENGTH, JOINTS = 0.6, 0.05, (0.75, 1.50)
# --- the motor: six BATES grains (cylindrical port, both ends burning) ---------------------------
PROPELLANT_DENSITY = 1800.0  # HTPB/AP/Al composite
GRAIN_OD = DIAMETER - 2 * WALL - 2 * INSULATION  # 0.188 m
GRAIN_PORT = 0.130
GRAIN_LENGTH, GRAIN_PITCH, GRAINS = 0.31, 0.32, 6  # 1 cm spacer between grains
GRAIN_START = 1.70
BURN_RATE_A_MM_S, BURN_RATE_N, BURN_RATE_P_REF = 7.0, 0.35, 7e6  # r = 7 mm/s·(p/7 MPa)^0.35
C_STAR, THRUST_COEFFICIENT, PEAK_PRESSURE = 1550.0, 1.50, 6.9e6  # m/s, sea level, Pa
IGNITION_S, TAIL_OFF_S = 0.05, 0.20
# --- lumped stations: the intervals each lump gathers -------------------------------------------
EDGES = [0.0, 0.25, 0.50, 0.75, 1.00, 1.25, 1.50, GRAIN_START,
         *[GRAIN_START + GRAIN_PITCH * k for k in range(1, GRAINS + 1)], LENGTH]
PAYLOAD_MASS = 40.0


@dataclass
class Part:
    """A component's share in one lump: mass, centroid x, own rotary inertia about its centroid
    (about a diameter), and whether it is propellant."""

    name: str
    mass: float
    x: float
    inertia: float
    propellant: bool = False


def tube_mass_per_metre(material: dict[str, float], r_out: float, wall: float) -> float:
    return material["rho"] * 2.0 * math.pi * (r_out - wall / 2.0) * wall


def tube_rigidity(material: dict[str, float], r_out: float, wall: float) -> float:
    """EI of a thin-walled tube, I = π r_m³ t (r_m the mean radius)."""
    return material["E"] * math.pi * (r_out - wall / 2.0) ** 3 * wall


def spread(parts: list[list[Part]], name: str, x0: float, x1: float, mass: float,
           radius: float, solid: bool = False) -> None:
    """A component of ``mass`` spread uniformly over [x0, x1]: each lump gets its share, a thin
    tube (or a solid cylinder) of that length about its own centroid."""
    for k, (lo, hi) in enumerate(itertools.pairwise(EDGES)):
        a, b = max(x0, lo), min(x1, hi)
        if b <= a:
            continue
        m = mass * (b - a) / (x1 - x0)
        # about a diameter: a solid cylinder m(3r² + l²)/12, a thin tube m(r²/2 + l²/12)
        own = m * ((3 * radius**2 + (b - a) ** 2) / 12 if solid
                   else radius**2 / 2 + (b - a) ** 2 / 12)
        parts[k].append(Part(name, m, 0.5 * (a + b), own))


def point(parts: list[list[Part]], name: str, x: float, mass: float, inertia: float) -> None:
    """A component at x, in the lump whose interval holds x."""
    k = next(i for i, (lo, hi) in enumerate(itertools.pairwise(EDGES)) if lo <= x < hi)
    parts[k].append(Part(name, mass, x, inertia))


def components() -> list[list[Part]]:
    parts: list[list[Part]] = [[] for _ in EDGES[:-1]]
    # nose shell: ρ t 2π r ds along the ogive, integrated per lump
    xs = np.linspace(0.0, NOSE_LENGTH, 3001)
    r = nose_radius("tangent_ogive", NOSE_LENGTH, RADIUS, xs)
    dm = GLASS_EPOXY["rho"] * WALL * 2.0 * math.pi * r * np.sqrt(1.0 + np.gradient(r, xs) ** 2)
    for k in range(3):
        sel = (xs >= EDGES[k]) & (xs <= EDGES[k + 1])
        m = float(np.trapezoid(dm[sel], xs[sel]))
        xc = float(np.trapezoid(dm[sel] * xs[sel], xs[sel]) / m)
        own = float(np.trapezoid(dm[sel] * ((xs[sel] - xc) ** 2 + 0.5 * r[sel] ** 2), xs[sel]))
        parts[k].append(Part("nose shell, E-glass/epoxy 3 mm", m, xc, own))
    point(parts, "avionics (telemetry, GPS), 0.10 m × r 0.05 m", 0.45, 2.0,
          2.0 * (3 * 0.05**2 + 0.10**2) / 12)
    point(parts, "nose bulkhead, aluminium disc r 0.08 m", 0.74, 0.8, 0.8 * 0.08**2 / 4)
    spread(parts, "payload tube, 6061-T6 3 mm", 0.75, 1.50,
           tube_mass_per_metre(AL_6061_T6, RADIUS, WALL) * 0.75, RADIUS - WALL / 2)
    spread(parts, "payload, a uniform solid cylinder r 0.09 m", 0.75, 1.50, PAYLOAD_MASS, 0.09,
           solid=True)
    point(parts, "recovery (parachute, deployment), 0.20 m × r 0.08 m", 0.875, 4.0,
          4.0 * (3 * 0.08**2 + 0.20**2) / 12)
    spread(parts, "motor case, 7075-T6 3 mm", 1.50, LENGTH,
           tube_mass_per_metre(AL_7075_T6, RADIUS, WALL) * (LENGTH - 1.50), RADIUS - WALL / 2)
    point(parts, "forward closure and igniter, disc r 0.09 m", 1.56, 2.5, 2.5 * 0.09**2 / 4)
    grain_end = GRAIN_START + GRAINS * GRAIN_PITCH
    r_ins = RADIUS - WALL - INSULATION / 2
    spread(parts, "insulation and liner, EPDM 3 mm", GRAIN_START, grain_end,
           EPDM["rho"] * 2 * math.pi * r_ins * INSULATION * (grain_end - GRAIN_START), r_ins)
    grain = grain_mass()
    grain_inertia = grain * (3 * ((GRAIN_OD / 2) ** 2 + (GRAIN_PORT / 2) ** 2)
                             + GRAIN_LENGTH**2) / 12
    for k in range(GRAINS):
        x = GRAIN_START + GRAIN_PITCH * (k + 0.5)
        point(parts, "BATES grain", x, grain, grain_inertia)
        parts[EDGES.index(GRAIN_START) + k][-1].propellant = True
    point(parts, "aft closure, disc r 0.09 m", 3.66, 2.0, 2.0 * 0.09**2 / 4)
    point(parts, "nozzle (graphite throat, phenolic exit cone), 0.20 m × r 0.07 m", 3.90, 5.0,
          5.0 * (3 * 0.07**2 + 0.20**2) / 12)
    fin = AL_6061_T6["rho"] * 0.008 * (0.30 + 0.12) / 2 * 0.20
    r_fin = RADIUS + 0.20 * (0.30 + 2 * 0.12) / (3 * (0.30 + 0.12))  # the fin's area centroid
    # two fins in the pitch plane swing at r_fin, all four have their chord extent (0.21 mean)
    point(parts, "4 fins, 6061-T6 8 mm", 3.81, 4 * fin, 2 * fin * r_fin**2 + 4 * fin * 0.21**2 / 12)
    point(parts, "fin can, 0.30 m × r 0.10 m tube", 3.83, 1.5, 1.5 * (0.10**2 / 2 + 0.30**2 / 12))
    return parts


def grain_mass() -> float:
    return PROPELLANT_DENSITY * math.pi / 4 * (GRAIN_OD**2 - GRAIN_PORT**2) * GRAIN_LENGTH


@dataclass
class Station:
    x: float
    mass: float
    inertia: float
    propellant: float
    propellant_inertia: float


def stations(parts: list[list[Part]]) -> list[Station]:
    """One lump per interval, at its centre of mass; J about it (own inertias plus m·e²)."""
    found = []
    for lump in parts:
        mass = sum(p.mass for p in lump)
        x = sum(p.mass * p.x for p in lump) / mass
        inertia = sum(p.inertia + p.mass * (p.x - x) ** 2 for p in lump)
        propellant = sum(p.mass for p in lump if p.propellant)
        p_inertia = sum(p.inertia + p.mass * (p.x - x) ** 2 for p in lump if p.propellant)
        found.append(Station(x, mass, inertia, propellant, p_inertia))
    return found


def rigidity_at(x: float) -> float:
    if x < NOSE_LENGTH:
        r = float(nose_radius("tangent_ogive", NOSE_LENGTH, RADIUS, x))
        return tube_rigidity(GLASS_EPOXY, r, WALL)
    if x < 1.50:
        return tube_rigidity(AL_6061_T6, RADIUS, WALL)
    return tube_rigidity(AL_7075_T6, RADIUS, WALL)


def span_rigidities(found: list[Station]) -> list[float]:
    """EI of each span between stations: its flexibility ∫ dx/EI(x) over the span (the pieces
    in series, each joint softened), as one uniform EI."""
    values = []
    for a, b in itertools.pairwise(found):
        xs = np.linspace(a.x, b.x, 4001)
        flexibility = np.array([1.0 / rigidity_at(v) for v in xs])
        for joint in JOINTS:
            flexibility = np.where(np.abs(xs - joint) < JOINT_LENGTH / 2,
                                   flexibility / JOINT_STIFFNESS, flexibility)
        values.append(float((b.x - a.x) / np.trapezoid(flexibility, xs)))
    return values


def burning_area(web_burnt: float) -> float:
    """The six grains' burning surface, m²: the port and both ends (the outside is bonded)."""
    d = GRAIN_PORT + 2 * web_burnt
    length = GRAIN_LENGTH - 2 * web_burnt
    return GRAINS * (math.pi * d * length + 2 * math.pi / 4 * (GRAIN_OD**2 - d**2))


def ballistics(points: int = 400) -> dict[str, np.ndarray | float]:
    """Quasi-steady internal ballistics: ρ r A_b = p A_t / c*, r = a pⁿ, F = C_F p A_t; the
    throat sized for PEAK_PRESSURE at the largest burning area. Time from web ignition."""
    a = BURN_RATE_A_MM_S * 1e-3 / BURN_RATE_P_REF**BURN_RATE_N
    web = min((GRAIN_OD - GRAIN_PORT) / 2, GRAIN_LENGTH / 2)
    w = np.linspace(0.0, web, points + 1)
    area = np.array([burning_area(v) for v in w])
    throat = PROPELLANT_DENSITY * a * C_STAR * area.max() / PEAK_PRESSURE ** (1 - BURN_RATE_N)
    pressure = (PROPELLANT_DENSITY * a * C_STAR * area / throat) ** (1 / (1 - BURN_RATE_N))
    rate = a * pressure**BURN_RATE_N
    t = np.concatenate([[0.0], np.cumsum(np.diff(w) / (0.5 * (rate[1:] + rate[:-1])))])
    return {"t": t, "thrust": THRUST_COEFFICIENT * pressure * throat, "pressure": pressure,
            "throat_area": throat, "web": web}


def thrust_curve() -> list[tuple[float, float]]:
    """The RASP points: a linear ignition rise over IGNITION_S, the ballistic curve (every 25th
    point), a blow-down over TAIL_OFF_S to 0. The rise and the blow-down burn the same
    propellant the quasi-steady model counts, so the whole curve is scaled to the impulse
    m_p·C_F·c* of the ballistics (Isp = C_F·c*/g0 = 237.1 s)."""
    b = ballistics()
    t, f = b["t"], b["thrust"]
    assert isinstance(t, np.ndarray) and isinstance(f, np.ndarray)
    curve = [(0.0, 0.0), (0.02, 0.6 * f[0]), (IGNITION_S, f[0])]
    curve += [(IGNITION_S + float(t[i]), float(f[i])) for i in range(25, t.size - 1, 25)]
    end = IGNITION_S + float(t[-1])
    curve += [(end, float(f[-1])), (end + 0.25 * TAIL_OFF_S, 0.45 * float(f[-1])),
              (end + 0.5 * TAIL_OFF_S, 0.15 * float(f[-1])), (end + TAIL_OFF_S, 0.0)]
    times = np.array([c[0] for c in curve])
    forces = np.array([c[1] for c in curve])
    wanted = GRAINS * grain_mass() * THRUST_COEFFICIENT * C_STAR
    scale = wanted / float(np.trapezoid(forces, times))
    return [(round(x, 3), round(y * scale, 0)) for x, y in curve[1:]]


def report() -> dict[str, object]:
    parts = components()
    found = stations(parts)
    spans = span_rigidities(found)
    b = ballistics()
    curve = thrust_curve()
    times = np.array([0.0] + [p[0] for p in curve])
    forces = np.array([0.0] + [p[1] for p in curve])
    print("components (lump: name, mass kg, x m, own J kg·m²)")
    for k, lump in enumerate(parts):
        for p in lump:
            print(f"  {k:2d} {p.name:58s} {p.mass:8.4f} {p.x:7.4f} {p.inertia:8.5f}")
    print("stations: x, mass, J, propellant, propellant J")
    for s in found:
        print(f"  {s.x:7.4f} {s.mass:9.4f} {s.inertia:8.5f} {s.propellant:8.4f} "
              f"{s.propellant_inertia:8.5f}")
    total = sum(s.mass for s in found)
    propellant = sum(s.propellant for s in found)
    print(f"total {total:.4f} kg, propellant {propellant:.4f} kg, dry {total - propellant:.4f} kg")
    print("span EI:", ", ".join(f"{v:.4g}" for v in spans))
    print(f"tube EI: 6061-T6 {tube_rigidity(AL_6061_T6, RADIUS, WALL):.4g}, 7075-T6 "
          f"{tube_rigidity(AL_7075_T6, RADIUS, WALL):.4g} N·m²")
    impulse = float(np.trapezoid(forces, times))
    throat = float(b["throat_area"])
    print(f"motor: throat {2 * math.sqrt(throat / math.pi) * 1000:.1f} mm, web "
          f"{float(b['web']) * 1000:.1f} mm, burn {times[-1]:.3f} s, total impulse "
          f"{impulse:.0f} N·s, Isp {impulse / propellant / 9.80665:.1f} s, pressure "
          f"{np.min(b['pressure']) / 1e6:.2f}…{np.max(b['pressure']) / 1e6:.2f} MPa")
    return {"stations": found, "spans": spans, "curve": curve, "propellant": propellant,
            "impulse": impulse}


def check(derived: dict[str, object]) -> list[str]:
    """The committed files against the derivation: each number within its written precision."""
    sys.path.insert(0, str(ROOT))
    from launchdiv_ros.core.io import load_vehicle
    from launchdiv_ros.core.io.rasp_motor import read_eng

    vehicle = load_vehicle(str(VEHICLE))
    s = vehicle.structure
    found: list[Station] = derived["stations"]  # type: ignore[assignment]
    problems = []
    for name, committed, wanted in (
            ("x", s.x, [v.x for v in found]), ("mass", s.mass, [v.mass for v in found]),
            ("rotary_inertia", s.rotary_inertia, [v.inertia for v in found]),
            ("propellant_mass", s.propellant_mass, [v.propellant for v in found]),
            ("propellant_rotary_inertia", s.propellant_rotary_inertia,
             [v.propellant_inertia for v in found]),
            ("flexural_rigidity", s.flexural_rigidity, derived["spans"])):
        if not np.allclose(committed, wanted, rtol=5e-4, atol=5e-5):
            problems.append(f"structure {name}: committed {list(committed)} != derived "
                            f"{[round(float(v), 5) for v in wanted]}")  # type: ignore[union-attr]
    motor = read_eng(MOTOR)
    curve = derived["curve"]
    points = np.array(curve)
    if not (np.allclose(motor.time[1:], points[:, 0]) and np.allclose(motor.thrust[1:],
                                                                        points[:, 1])):
        problems.append("config/sample_motor.eng: the thrust curve differs from the ballistics")
    if abs(motor.propellant_mass_kg - float(derived["propellant"])) > 0.01:  # type: ignore[arg-type]
        problems.append(f"motor propellant {motor.propellant_mass_kg} != {derived['propellant']}")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args()
    derived = report()
    problems = check(derived) if VEHICLE.exists() and MOTOR.exists() else ["files missing"]
    for problem in problems:
        print(f"MISMATCH: {problem}")
    print("committed files match the derivation" if not problems else "")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
