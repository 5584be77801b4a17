"""``launchdiv validate CONFIG [--json]``: check a vehicle file and summarise it."""

from __future__ import annotations

import argparse
import sys

from launchdiv_ros.cli.common import add_config_argument, add_json_flag, load_config, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "validate", help="check a vehicle file and print its summary",
        description="Validate a vehicle YAML file: length, L/D, mass, centre of mass, pitch "
                    "inertia and the station table, or the first rule it breaks (exit 2). "
                    "Besides every field's own rule, it applies what the graph's nodes check "
                    "later: the flight Mach number within an aerodynamic method's range, the "
                    "size of the sweep's stream, the modes (TMM) and the panel meshes.")
    add_config_argument(p)
    add_json_flag(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.core.preflight import check_vehicle

    vehicle = load_config(args.config)
    # Every rule a node would apply later (Mach range, stream size, modes, meshes): a file
    # validate accepts is never refused by the graph.
    for warning in check_vehicle(vehicle):
        print(f"launchdiv: warning: {warning}", file=sys.stderr)
    summary = vehicle.summary()
    if args.json:
        print_json(summary)
        return 0
    print(f"{vehicle.name}: valid")
    print(f"  length               {summary['length_m']:.4g} m")
    print(f"  reference diameter   {summary['reference_diameter_m']:.4g} m "
          f"(area {summary['reference_area_m2']:.5g} m²)")
    print(f"  L/D                  {summary['length_to_diameter']:.3g}")
    print(f"  total mass           {summary['total_mass_kg']:.4g} kg")
    print(f"  centre of mass       {summary['centre_of_mass_m']:.4g} m from the nose tip")
    print(f"  pitch inertia (cg)   {summary['pitch_inertia_kg_m2']:.4g} kg·m²")
    if vehicle.structure.has_propellant:
        burn = vehicle.propulsion
        rule = ("the trajectory's propellant_fraction column" if burn is None
                else burn.schedule_rule)
        print(f"  propellant           {summary['propellant_mass_kg']:.4g} kg, burning by "
              f"{rule}")
        print(f"  burnt out            {summary['burnt_out_mass_kg']:.4g} kg, centre of mass "
              f"{summary['burnt_out_centre_of_mass_m']:.4g} m")
    print(f"  fins                 {summary['fins']}")
    print(f"  degrees of freedom   {summary['degrees_of_freedom']}")
    a = vehicle.analysis
    print(f"  compare time         {a.compare_time:.4g} s ({a.compare_time_rule}); end "
          f"{a.end_time:.4g} s ({a.end_time_rule})")
    model = vehicle.uncertainty
    if model is not None:
        print(f"  uncertainty          {len(model.inputs)} inputs of {len(model.parameters)} "
              f"parameters, {len(model.correlations)} correlations (a sample recomputes: "
              f"{', '.join(sorted(model.stages))}; launchdiv montecarlo)")
    burning = vehicle.structure.has_propellant
    print("   #      x [m]   mass [kg]   J [kg·m²]   EI aft [N·m²]"
          + ("   propellant [kg]" if burning else ""))
    for i, st in enumerate(summary["stations"]):  # type: ignore[arg-type]
        ei = st["flexural_rigidity_aft_N_m2"]
        ei_text = f"{ei:13.4g}" if ei is not None else "            -"
        extra = f" {st['propellant_mass_kg']:17.4g}" if burning else ""
        print(f"  {i:2d} {st['x_m']:10.4f} {st['mass_kg']:11.4g} "
              f"{st['rotary_inertia_kg_m2']:11.4g} {ei_text}{extra}")
    return 0
