"""Study: mesh convergence of a finned vehicle's C_Nα and x_cp (docs/validation.md).

The presets, the family R (every count ×√2 per step, fin span included) with Richardson
estimates through three meshes of unequal ratio, the fin counts alone on the default body, and
the diagnosis of the slow order: the lifting fins' load by pressure integration beside their
circulation (Kutta–Joukowski on the wake's Kutta jumps), the fin-span node spacing, and the
same spanwise study on an isolated thin wing.

    .venv/bin/python bench/bench_convergence.py                      (the sample, M 0)
    .venv/bin/python bench/bench_convergence.py --vehicle legacy --mach 0.9 --no-r4
    (about two minutes a vehicle and Mach number; R4 alone about a minute)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from test_aero_loads import richardson  # noqa: E402

import launchdiv_ros.core.aero.mesh as mesh_module  # noqa: E402
import launchdiv_ros.core.aero.sections as sections  # noqa: E402
from launchdiv_ros.core.aero.mesh import FIN, Resolution  # noqa: E402
from launchdiv_ros.core.aero.sections import loads_mesh, sectional_slopes  # noqa: E402
from launchdiv_ros.core.aero.solver import solve_flow  # noqa: E402
from launchdiv_ros.core.aero.wing_mesh import thin_wing_mesh  # noqa: E402
from launchdiv_ros.core.io import load_vehicle  # noqa: E402

VEHICLES = {"sample": ROOT / "config" / "sample_vehicle.yaml",
            "legacy": ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"}


def circulation_lift(mesh, mu_normal: np.ndarray, mask: np.ndarray) -> float:
    """2 Σ |Γ| Δs (m²/rad, on q) of the wake strips shed by the panels in ``mask``: the lift
    their circulation carries (Kutta–Joukowski), which needs no surface gradient."""
    upper, lower = np.asarray(mesh.wake_upper), np.asarray(mesh.wake_lower)
    ends = mesh.vertices[np.asarray(mesh.wake_edges)]
    width = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    shed = mask[upper]
    return float(2.0 * np.sum(np.abs(mu_normal[upper] - mu_normal[lower])[shed] * width[shed]))


def solve(vehicle, resolution: Resolution, mach: float, label: str = "") -> tuple[float, float]:
    start = time.perf_counter()
    mesh = loads_mesh(vehicle, resolution)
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
    r = resolution
    print(f"{label}({r.axial}, {r.circumferential}, {r.chordwise}, {r.spanwise}) "
          f"{mesh.panel_count:6d} panels  C_Nα {loads.total_cn_alpha:.4f}  "
          f"x_cp {loads.x_cp:.4f} m  lifting fins: pressure {force[lifting].sum() / area:.4f}, "
          f"circulation {circulation_lift(mesh, flow.unit.mu_normal, lifting) / area:.4f}  "
          f"{seconds:.1f} s", flush=True)
    return loads.total_cn_alpha, loads.x_cp


@contextlib.contextmanager
def fin_span_nodes(kind: str):
    """Study only: the fins' spanwise node fractions replaced by ``kind`` (cosine = the mesh's
    own, uniform, or tip: a half-cosine clustered at the tip only)."""
    original = mesh_module._fin_layout

    def layout(*args, **kwargs):
        built = original(*args, **kwargs)
        n = built.eta.size - 1
        j = np.arange(n + 1) / n
        eta = {"cosine": built.eta, "uniform": j, "tip": np.sin(0.5 * np.pi * j)}[kind]
        return dataclasses.replace(built, eta=eta)

    # The loads' meshes are cached by resolution: forget them on the way in and out.
    sections._MESH_CACHE.clear()
    mesh_module._fin_layout = layout
    try:
        yield
    finally:
        mesh_module._fin_layout = original
        sections._MESH_CACHE.clear()


def isolated_wing() -> None:
    """Rectangular wing, aspect ratio 4, 1 % thick, 24 uniform chordwise rows, M 0."""
    for span in (8, 16, 32, 64):
        mesh = thin_wing_mesh("rectangular", 1.0, semispan=2.0, chordwise=24, spanwise=span)
        flow = solve_flow(mesh, 0.0, 0.0)
        everything = np.ones(mesh.panel_count, dtype=bool)
        print(f"isolated wing, span {span:2d}: {mesh.panel_count:5d} panels  C_Lα pressure "
              f"{flow.normal_force_slope_on_q / 4.0:.4f}, circulation "
              f"{circulation_lift(mesh, flow.unit.mu_normal, everything) / 4.0:.4f}", flush=True)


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
    for first in range(chords.size - 2):
        picked = slice(first, first + 3)
        for column, name in ((0, "C_Nα"), (1, "x_cp")):
            order, limit = richardson(1.0 / chords[picked], family[picked, column])
            print(f"Richardson R{first + 1}–R{first + 3} {name}: {limit:.4f} (p = {order:.2f})")
    for chord, span in ((12, 16), (12, 32), (12, 64), (16, 32), (24, 32), (24, 8), (36, 16)):
        solve(vehicle, Resolution(48, 24, chord, span), args.mach, "fins: ")
    for kind in ("uniform", "tip"):
        with fin_span_nodes(kind):
            for span in (8, 16, 32):
                solve(vehicle, Resolution(48, 24, 12, span), args.mach, f"span {kind}: ")
    isolated_wing()
    return 0


if __name__ == "__main__":
    sys.exit(main())
