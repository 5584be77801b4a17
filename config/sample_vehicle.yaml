# launchdiv_ros sample vehicle: a single-stage, fin-stabilised, solid-propellant sounding rocket.
#
# REPRESENTATIVE, NOT A FLOWN VEHICLE: every number below is traced to a material, a wall or a
# component; bench/derive_sample_vehicle.py derives the station lists from them and checks this
# file against the derivation (docs/vehicle-config.md, "The sample vehicle", lists the parts).
#
#   - body: 200 mm diameter, 4.00 m long (L/D = 20); a 0.75 m (3.75-calibre) tangent-ogive nose
#     of E-glass/epoxy, 3 mm wall (E = 20 GPa, rho = 1900 kg/m3), with 2.0 kg of avionics;
#   - payload section (0.75 ... 1.50 m): 6061-T6 tube, 3 mm wall (E = 68.9 GPa, rho = 2700),
#     EI = E pi r_m^3 t = 6.206e5 N m2 (r_m = 98.5 mm); a 40 kg payload spread along it and a 4 kg
#     recovery system at its front;
#   - motor (1.50 ... 4.00 m): the case is the airframe, 7075-T6, 3 mm wall (E = 71.7 GPa,
#     rho = 2810; hoop stress 6.9 MPa x 98.5 mm / 3 mm = 227 MPa, 2.2 below the 503 MPa yield),
#     EI = 6.458e5 N m2; 3 mm EPDM insulation; six BATES grains of HTPB/AP/Al (rho = 1800 kg/m3,
#     OD 188 mm, port 130 mm, 310 mm long on a 320 mm pitch) from x = 1.70 m, 8.083 kg each,
#     48.50 kg in all; closures, a 5 kg nozzle, four 6061-T6 fins (8 mm) and a fin can aft;
#   - the joints at 0.75 m and 1.50 m (bolted couplers) carry bending at 60 % of the tube's EI
#     over 5 cm; each span's EI is its flexibility, integral of dx/EI(x), made uniform;
#   - 14 lumps: the nose in three, the payload section in three, the forward closure, one per
#     grain, the aft end; each at its centre of mass, J about it (parts' own inertias + m e^2).
# Loaded 132.5 kg (centre of mass 2.119 m), burnt out 84.0 kg (1.807 m).
#
# The motor: config/sample_motor.eng (112.8 kN s, 4.444 s, Isp 237 s, about 26.7 kN), and its
# flight: config/sample_trajectory.csv (launchdiv trajectory, RocketPy: apogee 17.2 km at 55 s,
# maximum q 416 kPa at M 2.72 at t = 4.3 s, just before burn-out).
name: sounding_rocket_200mm

reference:
  diameter: 0.20          # m; area defaults to pi d^2/4 = 0.031416 m2

geometry:
  nose:
    shape: tangent_ogive
    length: 0.75          # m
  sections:
    - {length: 3.25, aft_diameter: 0.20}   # cylinder to the base at 4.00 m
  base: flat
  fins:
    count: 4
    root_chord: 0.30      # m
    tip_chord: 0.12       # m
    span: 0.20            # m, exposed semispan from the body surface
    sweep_length: 0.18    # m, tip leading edge aft of the root leading edge
    root_leading_edge_x: 3.68   # m from the nose tip (trailing edge 0.02 m ahead of the base)
    thickness: 0.008      # m
    roll_deg: 0.0         # a fin pair in the pitch plane ("+" configuration)

structure:
  stations:
    x:              [0.1637, 0.4334, 0.6815, 0.8750, 1.1250, 1.3750, 1.5718, 1.8600, 2.1800, 2.5000, 2.8200, 3.1400, 3.4600, 3.8228]
    mass:           [0.2741, 2.6718, 1.6638, 18.5866, 14.5866, 14.5866, 3.5435, 10.4151, 10.4151, 10.4151, 10.4151, 10.4151, 10.4151, 14.1114]
    rotary_inertia: [0.00120, 0.01046, 0.01504, 0.12878, 0.10905, 0.10905, 0.01478, 0.12215, 0.12215, 0.12215, 0.12215, 0.12215, 0.12215, 0.23878]
    # What burns away (included in mass and rotary_inertia above): each grain's mass and its
    # hollow-cylinder inertia m (3 (R^2 + r^2) + l^2)/12 about the station; every grain burns
    # alike (BATES), so the propellant fraction is the same at every station.
    propellant_mass:           [0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 8.0831, 8.0831, 8.0831, 8.0831, 8.0831, 8.0831, 0.0000]
    propellant_rotary_inertia: [0.00000, 0.00000, 0.00000, 0.00000, 0.00000, 0.00000, 0.00000, 0.09113, 0.09113, 0.09113, 0.09113, 0.09113, 0.09113, 0.00000]
  flexural_rigidity: [3.31e+04, 1.4e+05, 2.747e+05, 6.206e+05, 6.206e+05, 5.387e+05, 6.458e+05, 6.458e+05, 6.458e+05, 6.458e+05, 6.458e+05, 6.458e+05, 6.458e+05]   # N m2, one per span

# How the propellant burns when a trajectory carries no propellant_fraction column: the motor
# file's cumulative impulse (the mass flow follows the thrust), 1 at ignition, 0 at burn-out.
propulsion:
  burn_time: 4.444         # s
  schedule:
    time:                [0.000, 0.020, 0.050, 0.311, 0.572, 0.832, 1.093, 1.353, 1.613, 1.874, 2.134, 2.395, 2.657, 2.919, 3.182, 3.446, 3.711, 3.977, 4.244, 4.294, 4.344, 4.444]
    propellant_fraction: [1.00000, 0.99859, 0.99294, 0.93134, 0.86947, 0.80765, 0.74546, 0.68347, 0.62151, 0.55942, 0.49774, 0.43608, 0.37453, 0.31337, 0.25247, 0.19190, 0.13173, 0.07204, 0.01292, 0.00495, 0.00165, 0.00000]

# The flight point of this file (launchdiv divergence, launchdiv run): M = 0.9, the last Mach
# number the subsonic panel method covers on the ascent, reached at t = 1.514 s, where
# q = 55954 Pa and lambda_ref = q A_ref = 1757.8 N. The structure of this file is the full one;
# at that time 64.5 % of the propellant is left: `launchdiv divergence --trajectory
# config/sample_trajectory.csv --time 1.514` analyses the vehicle as it is then, and
# `launchdiv envelope` the whole flight.
flight:
  mach: 0.9
  alpha_deg: 5.0
  reference_lambda: 1757.8    # N, operating q A_ref for the margin

# The compare time follows the structure (1.105 first elastic periods, docs/method.md §4): it
# changes as the propellant burns, and the envelope derives it again at every state.
analysis:
  time_step: 0.001
  end_time: auto
  compare_time: auto
  modes: 9
  # brackets the criterion's lambda_div at this file's point (113.3 kN; the exact boundary, the
  # verdict's, is a divergence at 119.0 kN)
  lambda_sweep: {start: 100000.0, stop: 130000.0, step: 5000.0}   # N
  alpha_study_deg: [1.0, 2.0, 5.0]

# What `launchdiv montecarlo` draws (docs/vehicle-config.md, `uncertainty`); every other command
# ignores this section. Structure and loads only: the panel solve stays shared, a sample costs
# milliseconds. Drawing geometry or flight.mach makes every sample solve its own panels.
# Spans (structure.flexural_rigidity): 0-1 the glass nose, 2 and 5 the couplers at 0.75 m and
# 1.50 m, 3-4 the payload tube, 6-12 the motor case.
uncertainty:
  parameters:
    # The motor case, one 7075-T6 tube: E +-2 % and the wall 3.0 +-0.12 mm (I is proportional
    # to t) move all its spans together, sigma about 4.5 %.
    - field: structure.flexural_rigidity
      elements: [6, 7, 8, 9, 10, 11, 12]
      name: motor_case_EI
      scale: {distribution: normal, sigma: 0.045}
    - field: structure.flexural_rigidity
      elements: [3, 4]
      name: payload_tube_EI
      scale: {distribution: normal, sigma: 0.045}
    # The glass-fibre nose: a lay-up is known less well than a drawn tube.
    - field: structure.flexural_rigidity
      elements: [0, 1]
      name: nose_EI
      scale: {distribution: normal, sigma: 0.08}
    # The bolted couplers: joint stiffness known to +-20 % at best, each on its own.
    - field: structure.flexural_rigidity
      elements: [2, 5]
      per_element: true
      name: coupler_EI
      scale: {distribution: uniform, low: 0.8, high: 1.2}
    # Every lumped mass +-3 % on its own (weighing and the lumping of the parts).
    - field: structure.stations.mass
      per_element: true
      scale: {distribution: uniform, low: 0.97, high: 1.03}
    # The propellant density (1800 +-15 kg/m3) moves every grain together, and the station
    # masses and inertias that include it.
    - field: structure.stations.propellant_mass
      name: propellant_density
      scale: {distribution: normal, sigma: 0.0083}
    - field: structure.stations.rotary_inertia
      scale: {distribution: normal, sigma: 0.05}
    # The panel method against Barrowman and the flight data of similar vehicles: C_N_alpha
    # +-5 %, the centre of pressure +-2 cm (a tenth of a calibre).
    - field: loads.cn_alpha
      scale: {distribution: normal, sigma: 0.05}
    - field: loads.x_cp
      shift: {distribution: normal, sigma: 0.02, low: -0.06, high: 0.06}   # m, aft +
    # The dynamic pressure of the operating point (the speed and the air density): +-10 %.
    - field: flight.reference_lambda
      scale: {distribution: lognormal, sigma: 0.1}
  correlations:
    # Fin lift above the estimate raises C_N_alpha and moves the centre of pressure aft.
    - between: [loads.cn_alpha, loads.x_cp]
      coefficient: 0.5
