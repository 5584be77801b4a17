"""Study: mesh convergence of a finned vehicle's C_Nα and x_cp (docs/validation.md).

The presets, the family R (every count ×√2 per step, fin span included) with Richardson
estimates through three meshes of unequal ratio, where the family is monotone, and by parts
(the body's share, the lifting fins' circulation and their pressure less their circulation,
each extrapolated on its own); the fin counts alone on the default body; the fins' conditions at
their centroids beside the mesh's θ-midpoints; and the same spanwise study on an isolated thin
wing with both rules.

    .venv/bin/python bench/bench_convergence.py                      (the sample, M 0)
    .venv/bin/python bench/bench_convergence.py --vehicle legacy --mach 0.9 --no-r4
    (about a minute a vehicle and Mach number on an idle machine, R4 most of it)
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from test_aero_loads import circulation_lift, richardson  # noqa: E402

from launchdiv_ros.core.aero.mesh import FIN, Resolution  # noqa: E402
from launchdiv_ros.core.aero.sections import loads_mesh, sectional_slopes  # noqa: E402
from launchdiv_ros.core.aero.solver import solve_flow  # noqa: E402
from launchdiv_ros.core.aero.wing_mesh import thin_wing_mesh  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402

VEHICLES = {"sample": ROOT / "config" / "sample_vehicle.yaml",
            "legacy": ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"}


def solve(vehicle, resolution: Resolution, mach: float, label: str = "",
          centroids: bool = False) -> tuple[float, float, float, float]:
    """C_Nα, x_cp (m), the lifting fins' pressure lift and circulation lift (on A_ref) of one
    mesh; ``centroids`` imposes the fins' conditions at their centroids (for comparison)."""
    start = time.perf_counter()
    mesh = loads_mesh(vehicle, resolution)
    if centroids:
        mesh = dataclasses.replace(mesh, collocation=None)
    area = float(vehicle.reference.area)
    slopes = sectional_slopes(mesh, vehicle.structure.x, vehicle.geometry.length, mach, area,
                              float(vehicle.reference.diameter))
    seconds = time.perf_counter() - start
    loads, flow = slopes.loads, slopes.flow
    # The lifting fins: those whose plane is within 60° of the horizontal (fin k stands at
    # roll angle φ_k from the top, so a fin at φ = 90° lies in the x–y plane).
    fins = vehicle.geometry.fins
    fin_index = np.asarray(mesh.component) - FIN
    roll = np.radians(fins.roll_deg + 360.0 * np.maximum(fin_index, 0) / fins.count)
    lifting = (fin_index >= 0) & (np.abs(np.sin(roll)) > 0.5)
    force = -(flow.dcp_dalpha * mesh.areas) * mesh.normals[:, 2]
    pressure = float(force[lifting].sum() / area)
    circulation = circulation_lift(mesh, flow.unit.mu_normal, lifting) / area
    r = resolution
    print(f"{label}({r.axial}, {r.circumferential}, {r.chordwise}, {r.spanwise}) "
          f"{mesh.panel_count:6d} panels  C_Nα {loads.total_cn_alpha:.4f}  "
          f"x_cp {loads.x_cp:.4f} m  lifting fins: pressure {pressure:.4f}, "
          f"circulation {circulation:.4f}  {seconds:.1f} s", flush=True)
    return loads.total_cn_alpha, loads.x_cp, pressure, circulation


def isolated_wing() -> None:
    """Rectangular wing, aspect ratio 4, 1 % thick, 12 uniform chordwise rows, M 0: the
    circulation lift with the conditions at the θ-midpoints (the mesh's) and at the centroids."""
    for span in (8, 16, 32, 64):
        mesh = thin_wing_mesh("rectangular", 1.0, semispan=2.0, chordwise=12, spanwise=span)
        lifts = []
        for built in (mesh, dataclasses.replace(mesh, collocation=None)):
            flow = solve_flow(built, 0.0, 0.0)
            lifts.append(circulation_lift(built, flow.unit.mu_normal) / 4.0)
        print(f"isolated wing, span {span:2d}: {mesh.panel_count:5d} panels  C_Lα circulation "
              f"θ-midpoints {lifts[0]:.4f}, centroids {lifts[1]:.4f}", flush=True)


def fit(label: str, chords: np.ndarray, values: np.ndarray) -> float | None:
    """Print and return the Richardson limit through three meshes, or None if not monotone."""
    steps = np.diff(values)
    if not (np.all(steps > 0) or np.all(steps < 0)) or abs(steps[0]) <= abs(steps[1]):
        print(f"{label}: not monotone and contracting ({', '.join(f'{v:.4f}' for v in values)})")
        return None
    try:
        order, limit = richardson(1.0 / chords, values)
    except ValueError:  # an observed order above 6: converged to the finest mesh's digits
        print(f"{label}: converged, {values[-1]:.4f} (order > 6)")
        return None
    print(f"{label}: {limit:.4f} (p = {order:.2f})")
    return limit


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=sorted(VEHICLES), default="sample")
    parser.add_argument("--mach", type=float, default=0.0)
    parser.add_argument("--no-r4", action="store_true", help="skip R4 (22,000 panels)")
    args = parser.parse_args()
    vehicle = load_vehicle(str(VEHICLES[args.vehicle]))
    print(f"{args.vehicle}, M {args.mach:g}")
    for name in ("default", "fine"):
        solve(vehicle, Resolution.preset(name), args.mach, f"{name}: ")
    chords = np.array([12, 17, 24] if args.no_r4 else [12, 17, 24, 34])
    family = np.array([solve(vehicle, Resolution(4 * c, 2 * c, c, c), args.mach, f"R{k + 1}: ")
                       for k, c in enumerate(chords)])
    body = family[:, 0] - family[:, 2]
    gap = family[:, 2] - family[:, 3]
    for first in range(chords.size - 2):
        picked = slice(first, first + 3)
        tag = f"R{first + 1}–R{first + 3}"
        fit(f"Richardson {tag} C_Nα", chords[picked], family[picked, 0])
        fit(f"Richardson {tag} x_cp", chords[picked], family[picked, 1])
        parts = [fit(f"  {tag} body share", chords[picked], body[picked]),
                 fit(f"  {tag} fins' circulation", chords[picked], family[picked, 3]),
                 fit(f"  {tag} fins' pressure − circulation", chords[picked], gap[picked])]
        # A part already converged (no contracting fit) enters at its finest value.
        finest = (body[picked][-1], family[picked, 3][-1], gap[picked][-1])
        total = sum(f if f is not None else v for f, v in zip(parts, finest, strict=True))
        print(f"by parts {tag} C_Nα: {total:.4f}")
    for chord, span in ((12, 16), (12, 32), (17, 12), (24, 12), (34, 12), (48, 12)):
        solve(vehicle, Resolution(48, 24, chord, span), args.mach, "fins: ")
    for axial, circumferential in ((96, 24), (48, 48)):
        solve(vehicle, Resolution(axial, circumferential, 12, 8), args.mach, "body: ")
    for span in (8, 16, 32):
        solve(vehicle, Resolution(48, 24, 12, span), args.mach, "centroids: ", centroids=True)
    isolated_wing()
    return 0


if __name__ == "__main__":
    sys.exit(main())
