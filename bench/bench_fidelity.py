"""Study: how far the verdicts can be trusted (the numbers of docs/method.md §1, §4 and §5).

1. the observed order of each stepping method against the exact propagator;
2. the energy over 3 s, without air and with air below the boundary;
3. λ_div against Δt for each method on the sample, at the sample's fixed 15 ms and at the
   compare time of the `auto` rule;
4. the slope criterion against the exact boundary on vehicles of different stiffness, at the
   fixed 15 ms and at the `auto` compare time;
5. the exact boundary of the sample with and without the aerodynamic damping.

"The sample" is the previous sample vehicle, test/data/legacy_sample_vehicle.yaml, as in
docs/method.md §1–5.

    .venv/bin/python bench/bench_fidelity.py          (about a minute)
"""

from __future__ import annotations

import copy
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from aeroelastic_cases import slender_vehicle, soft_vehicle  # noqa: E402

from launchdiv_ros.core import timing  # noqa: E402
from launchdiv_ros.core.divergence import divergence_sweep, slope_criterion  # noqa: E402
from launchdiv_ros.core.io import parse_yaml_text, vehicle_from_mapping  # noqa: E402
from launchdiv_ros.core.modal import modal_basis  # noqa: E402
from launchdiv_ros.core.pipeline import prepare  # noqa: E402
from launchdiv_ros.core.response import (  # noqa: E402
    METHODS,
    GustStepper,
    modal_energy,
    modal_operators,
    simulate_gust,
)
from launchdiv_ros.core.stability import stability_boundary  # noqa: E402

SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
ALPHA0 = math.radians(5.0)


def criterion_root(basis, loads, values, dt, compare, method, speed=None) -> float | None:
    """λ_div (N): the first stable → unstable change of Δφ on ``values``, refined by Brent."""
    end = max(timing.END_TIME_FACTOR * compare, compare + dt)
    ops = modal_operators(basis, loads, speed)
    sweep = divergence_sweep(basis, loads, values, ALPHA0, dt, end, compare, 1.0, method,
                             keep_responses=False, flight_speed=speed)
    runs = sweep.runs
    for left, right in itertools.pairwise(runs):
        if left.stable and not right.stable:
            def delta(lam: float) -> float:
                response = simulate_gust(basis, loads, lam, ALPHA0, dt, end, method,
                                         operators=ops)
                return slope_criterion(response.time, response.local_incidence, ALPHA0,
                                       compare).delta_phi
            return float(scipy.optimize.brentq(delta, left.lambda_N, right.lambda_N,
                                               xtol=1e-6 * right.lambda_N))
    return None


def order_study(name, basis, loads, lam) -> None:
    exact = simulate_gust(basis, loads, lam, ALPHA0, 1e-3, 0.016, "exact")
    steps = [1e-3 / 2**k for k in range(5)]
    for method in METHODS:
        errors = []
        for dt in steps:
            run = simulate_gust(basis, loads, lam, ALPHA0, dt, 0.016, method)
            stride = round(1e-3 / dt)
            errors.append(float(np.max(np.abs(run.local_incidence[::stride]
                                              - exact.local_incidence))))
        orders = ", ".join(f"{math.log2(a / b):.3f}" for a, b in itertools.pairwise(errors)
                           if b > 1e-14)
        print(f"  {name:34s} {method:8s} error at 1 ms {errors[0]:.3e} rad; "
              f"orders {orders or 'round-off'}")


def energy_study(basis, loads, boundary) -> None:
    omega = basis.frequencies
    rng = np.random.default_rng(7)
    q0 = rng.normal(size=omega.size) * 1e-3
    qdot0 = rng.normal(size=omega.size) * 1e-2
    print("  without air (λ = 0, a random start), 3 s at Δt = 1 ms: max |E − E0|/E0")
    for method in METHODS:
        run = simulate_gust(basis, loads, 0.0, ALPHA0, 1e-3, 3.0, method, initial_q=q0,
                            initial_qdot=qdot0)
        energy = modal_energy(run.modal_q, run.modal_qdot, omega)
        print(f"    {method:8s} {np.max(np.abs(energy - energy[0])) / energy[0]:.2e}")
    print(f"  with air below the boundary ({boundary:.0f} N), gust α0 = 5°, 3 s at Δt = 1 ms:")
    print("    λ [N]   method    spectral radius − 1   growth [1/s]   max|α| first 0.5 s → "
          "last 0.5 s [rad]")
    for lam in (900.0, 20000.0, 40000.0, 50000.0):
        for method in METHODS:
            stepper = GustStepper(basis, loads, lam, ALPHA0, 1e-3, method)
            radius = float(np.max(np.abs(np.linalg.eigvals(stepper.step_map[0]))))
            run = simulate_gust(basis, loads, lam, ALPHA0, 1e-3, 3.0, method)
            alpha = np.max(np.abs(run.local_incidence), axis=1)
            half = round(0.5 / 1e-3)
            print(f"    {lam:7.0f}  {method:8s}  {radius - 1.0:+.2e}            "
                  f"{math.log(radius) / 1e-3:+8.3f}      {np.max(alpha[:half]):.3f} → "
                  f"{np.max(alpha[-half:]):.4g}")


def step_study(basis, loads, boundary, auto_compare) -> None:
    values = np.linspace(25000.0, 65000.0, 41)
    print("  Δt [ms]  method    λ_div at 15 ms [N]   λ_div at auto "
          f"{auto_compare * 1e3:.1f} ms [N]   (exact boundary {boundary:.0f} N)")
    for dt in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        for method in METHODS:
            fixed = criterion_root(basis, loads, values, dt, 0.015, method)
            auto = criterion_root(basis, loads, values, dt, auto_compare, method)
            print(f"  {dt * 1e3:6.3f}   {method:8s}  {fixed:12.0f}          {auto:12.0f}")


def vehicle_study(cases) -> None:
    print("  vehicle                      T1 [s]   t_auto [s]  λ_div 15 ms [N] (×boundary)   "
          "λ_div auto [N] (×boundary)   boundary [N]")
    for name, basis, loads in cases:
        omega = float(basis.frequencies[2])
        period = 2.0 * math.pi / omega
        auto = timing.COMPARE_PERIODS * period
        found = stability_boundary(basis, loads, 1e8)
        lam_b = found.lambda_N
        cells = []
        for compare in (0.015, auto):
            values = np.geomspace(0.05 * lam_b, 60.0 * lam_b, 400)
            root = criterion_root(basis, loads, values, 1e-3, compare, "averaged")
            cells.append("not bracketed" if root is None
                         else f"{root:10.4g} ({root / lam_b:6.3f})")
        print(f"  {name:26s} {period:7.4f}   {auto:7.4f}    {cells[0]:27s}   {cells[1]:27s} "
              f"{lam_b:10.4g} ({found.kind})")


def main() -> int:
    start = time.perf_counter()
    vehicle = vehicle_from_mapping(parse_yaml_text(SAMPLE.read_text()))
    prepared = prepare(vehicle)
    basis, loads = prepared.basis, prepared.loads
    boundary = stability_boundary(basis, loads, 1e6)
    period = 2.0 * math.pi / float(basis.frequencies[2])
    auto_compare = timing.COMPARE_PERIODS * period
    print(f"sample: first elastic {basis.frequencies[2]:.2f} rad/s (T1 = {period:.5f} s), auto "
          f"t_compare = {auto_compare:.5f} s; exact boundary {boundary.lambda_N:.1f} N "
          f"({boundary.kind})")

    print("\n1. observed order (max |α − α_exact| on the 1 ms samples to 16 ms, Δt halved "
          "from 1 ms)")
    stiff_basis, stiff_loads, _ = slender_vehicle()
    order_study("synthetic stiff beam, λ = 2e5 N", stiff_basis, stiff_loads, 2.0e5)
    order_study("sample, λ = 39.8 kN", basis, loads, 39800.0)

    print("\n2. energy")
    energy_study(basis, loads, boundary.lambda_N)

    print("\n3. λ_div against Δt on the sample (first sign change of Δφ, refined by Brent)")
    step_study(basis, loads, boundary.lambda_N, auto_compare)

    print("\n4. the slope criterion against the exact boundary (averaged, Δt = 1 ms)")
    data = parse_yaml_text(SAMPLE.read_text())
    softer = copy.deepcopy(data)
    softer["structure"]["flexural_rigidity"] = [v / 40.0 for v in
                                                data["structure"]["flexural_rigidity"]]
    soft_sample = vehicle_from_mapping(softer)
    soft_sample_basis = modal_basis(soft_sample.structure, count=soft_sample.analysis.modes)
    soft_basis, soft_loads, _ = soft_vehicle()
    vehicle_study([
        ("stiff (synthetic beam)", stiff_basis, stiff_loads),
        ("sample (panel + TMM)", basis, loads),
        ("soft (synthetic)", soft_basis, soft_loads),
        ("sample, EI ÷ 40 (TMM)", soft_sample_basis, loads),
    ])

    print("\n5. the sample with the aerodynamic damping (U∞ = M·a)")
    speed = vehicle.flight.speed
    for label, value in (("without", None), ("with", speed)):
        found = stability_boundary(basis, loads, 1e6, flight_speed=value)
        values = np.linspace(25000.0, 90000.0, 66)
        roots = [criterion_root(basis, loads, values, 1e-3, compare, "averaged", value)
                 for compare in (0.015, auto_compare)]
        shown = ["none" if r is None else f"{r:.0f} N" for r in roots]
        print(f"  {label:7s} damping: boundary {found.lambda_N:.1f} N ({found.kind}, "
              f"{found.frequency_rad_s:.3g} rad/s); criterion λ_div at 15 ms {shown[0]}, at "
              f"auto {shown[1]}")
    # With the damping the criterion reads the incidence the loads see, α0 − ψ − ẏ/U∞; read on
    # the slope alone (α0 − ψ) it moves the other way.
    def slope_delta(lam: float) -> float:
        run = simulate_gust(basis, loads, lam, ALPHA0, 1e-3, timing.END_TIME_FACTOR
                            * auto_compare, "averaged", flight_speed=speed)
        return slope_criterion(run.time, ALPHA0 - run.slope, ALPHA0, auto_compare).delta_phi
    grid = np.linspace(25000.0, 90000.0, 66)
    signs = [slope_delta(lam) for lam in grid]
    change = next(i for i in range(grid.size - 1) if signs[i] < 0.0 <= signs[i + 1])
    root = scipy.optimize.brentq(slope_delta, grid[change], grid[change + 1])
    print(f"  with    damping, the criterion read on α0 − ψ alone: λ_div at auto {root:.0f} N")
    print("  one-step maps with damping, λ = 40 kN: largest |eigenvalue| − 1 (growth 1/s)")
    for dt in (1e-3, 1e-4):
        cells = []
        for method in METHODS:
            phi, _ = GustStepper(basis, loads, 40000.0, ALPHA0, dt, method,
                                 flight_speed=speed).step_map
            radius = float(np.max(np.abs(np.linalg.eigvals(phi))))
            cells.append(f"{method} {radius - 1.0:+.1e} ({math.log(radius) / dt:+.3f})")
        print(f"    Δt = {dt * 1e3:g} ms: " + ", ".join(cells))
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
