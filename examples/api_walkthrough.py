"""A notebook's walk through ``launchdiv_ros.api`` (docs/api.md), as a script.

Loads a vehicle (the sample by default), solves its modes and its station loads, runs the
divergence sweep and reads its verdict, then, given a recorded bag, reads it as pandas
DataFrames. Run it from the repository:

    .venv/bin/python examples/api_walkthrough.py                      # the sample vehicle
    .venv/bin/python examples/api_walkthrough.py --resolution coarse --lambda 100000,110000,120000
    .venv/bin/python examples/api_walkthrough.py --bag runs/<run>/bag --json

Every number is SI (m, kg, N, rad/s; angles in rad but α0 in deg). ``--json`` prints the key
numbers as one JSON document instead of the text: the same values ``launchdiv divergence
--json`` prints for the same vehicle and options (test/test_api.py compares them).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from launchdiv_ros import api

SAMPLE = Path(__file__).resolve().parents[1] / "config" / "sample_vehicle.yaml"


def walkthrough(config: str, resolution: str, lambdas: list[float] | None,
                bag: str | None) -> dict:
    """The key numbers of each step, as a JSON-ready mapping."""
    # 1. A vehicle file: validated on load (one line naming the field on a broken rule).
    vehicle = api.load_vehicle(config)
    # 2. The free-free modes of its lumped structure (TMM), rigid two first.
    basis = api.modes(vehicle)
    # 3. The station load slopes at its flight Mach number (panel method).
    loads = api.loads(vehicle, resolution=resolution)
    # 4. The divergence sweep: the paper's criterion, λ_div, the exact boundary, the verdict.
    report = api.divergence(vehicle, lambdas, resolution=resolution)
    document = api.divergence_document(report)
    result = {
        "vehicle": vehicle.name,
        "mass_kg": vehicle.structure.total_mass,
        "first_elastic_rad_s": float(basis.frequencies[2]),
        "cn_alpha_per_rad": float(loads.cn_alpha.sum()),
        "lambda_div_N": document["lambda_div_N"],
        "stability_boundary_N": document["stability_boundary"]["lambda_N"],
        "verdict_lambda_N": document["verdict"]["lambda_N"],
        "verdict_margin_percent": document["verdict"]["margin_percent"],
        "runs": [{"lambda_N": r["lambda_N"], "delta_phi_rad": r["delta_phi_rad"],
                  "state": r["state"]} for r in document["runs"]],
    }
    if bag is not None:
        # 5. A recorded bag as DataFrames (needs pandas: pip install -e ".[export]").
        frames = api.read_bag(bag)
        samples, verdicts, sweeps = frames.samples, frames.verdicts, frames.sweeps
        nose = samples[samples.station == 0]
        result["bag"] = {
            "samples": len(samples), "runs": int(samples.run_id.nunique()),
            "verdicts": len(verdicts), "sweeps": len(sweeps),
            "largest_nose_incidence_rad": float(nose.local_incidence_rad.max()),
            "lambda_div_N": [None if math.isnan(v) else v for v in sweeps.lambda_div_N],
            "notes": list(frames.notes),
        }
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(SAMPLE), help="vehicle YAML file")
    parser.add_argument("--resolution", default="default", help="panel mesh preset")
    parser.add_argument("--lambda", dest="lambdas", default=None, metavar="L1,L2,...",
                        help="λ values, N (default: the vehicle's sweep)")
    parser.add_argument("--bag", default=None, help="a recorded bag to read as DataFrames")
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = parser.parse_args(argv)
    lambdas = None if args.lambdas is None else [float(v) for v in args.lambdas.split(",")]
    try:
        result = walkthrough(args.config, args.resolution, lambdas, args.bag)
    except api.InputError as err:
        print(f"api_walkthrough: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['vehicle']}: {result['mass_kg']:.4g} kg, first elastic mode "
          f"{result['first_elastic_rad_s']:.5g} rad/s, "
          f"C_Nα {result['cn_alpha_per_rad']:.4g} /rad")
    for run in result["runs"]:
        print(f"  λ = {run['lambda_N']:8.1f} N   Δφ = {run['delta_phi_rad']:+.5f} rad   "
              f"{run['state']}")
    print(f"λ_div = {result['lambda_div_N']} N (criterion), boundary "
          f"{result['stability_boundary_N']} N, verdict margin "
          f"{result['verdict_margin_percent']} %")
    if "bag" in result:
        b = result["bag"]
        print(f"bag: {b['samples']} samples of {b['runs']} runs, {b['verdicts']} verdicts, "
              f"{b['sweeps']} sweeps, λ_div {b['lambda_div_N']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
