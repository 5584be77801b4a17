# The previous sample vehicle (160 mm, L/D 23, no propellant model), kept for the tests that
# assert its numbers (λ_div, the boundary, the panel loads, the modes). The sample is now
# config/sample_vehicle.yaml.
# launchdiv_ros sample vehicle: a representative slender, fin-stabilised, unguided sounding rocket.
#
# This vehicle is REPRESENTATIVE, NOT THE PAPER'S: the reference paper (Abbas et al.) does not
# publish its structural data as numbers, only as plots. The numbers below are built from first
# principles so that a reader can check them:
#   - body: 160 mm diameter, 3.68 m long (L/D = 23), 4-calibre tangent-ogive nose;
#   - motor case (x = 1.104 … 3.68 m): 2024-T3 aluminium tube, E = 73 GPa, 2.5 mm wall,
#     I = π r³ t = 4.02e-6 m⁴, EI ≈ 2.9e5 N·m²; an HTPB/AP grain (ρ ≈ 1750 kg/m³, 155 mm OD)
#     gives 12.1 kg per 0.368 m segment, plus 1.3 kg of case: 13.4 kg a segment;
#   - payload and nose (x < 1.104 m): glass-fibre skin with an aluminium payload frame, lighter
#     and softer (EI 1.6e5 … 2.2e5 N·m²); the separation joint at 1.1 m is softened to 2.0e5;
#   - aft station: the nozzle and fin can add 2.4 kg;
#   - rotary inertia of each lump: J = m (3 r² + l²)/12, a solid cylinder of the segment length
#     l = 0.368 m and radius r = 0.08 m.
# Ten lumped stations at the centres of ten equal segments, as in the paper's model.
name: sample_sounding_rocket

reference:
  diameter: 0.16          # m; area defaults to π d²/4 = 0.020106 m²

geometry:
  nose:
    shape: tangent_ogive
    length: 0.64          # m (4 calibres)
  sections:
    - {length: 3.04, aft_diameter: 0.16}   # cylinder to the base
  base: flat
  fins:
    count: 4
    root_chord: 0.24      # m
    tip_chord: 0.12       # m
    span: 0.16            # m, exposed semispan from the body surface
    sweep_length: 0.12    # m, tip leading edge aft of the root leading edge
    root_leading_edge_x: 3.42   # m from the nose tip (trailing edge 0.02 m ahead of the base)
    thickness: 0.006      # m
    roll_deg: 0.0         # a fin pair in the pitch plane ("+" configuration)

structure:
  stations:
    x:              [0.184, 0.552, 0.920, 1.288, 1.656, 2.024, 2.392, 2.760, 3.128, 3.496]
    mass:           [3.2,   5.6,   7.4,   13.4,  13.4,  13.4,  13.4,  13.4,  13.4,  15.8]
    rotary_inertia: [0.0412, 0.0722, 0.0954, 0.1727, 0.1727, 0.1727, 0.1727, 0.1727, 0.1727, 0.2036]
  flexural_rigidity: [1.6e5, 1.9e5, 2.0e5, 2.9e5, 2.9e5, 2.9e5, 2.9e5, 2.9e5, 2.9e5]   # N·m², one per span

# The operating point is the top of the subsonic solver's range at sea level (ISA):
# q = (γ/2)·p·M² = 0.7 × 101325 Pa × 0.8² = 45.39 kPa, so λ_ref = q·A_ref = 912.7 N. A metal
# airframe this stiff is far from divergence at subsonic speed: the sweep below is where the
# paper's criterion at its fixed 15 ms puts λ_div (≈ 40 kN); the exact boundary, which the
# verdict and its margin use, is a divergence at 55.5 kN (docs/method.md §4).
flight:
  mach: 0.8
  alpha_deg: 5.0
  reference_lambda: 912.7    # N, operating q·A_ref for the margin

# The paper's fixed times, kept so that Table 1 is read where the paper reads its own. This
# vehicle's first elastic period is 36 ms: `compare_time: auto` and `end_time: auto` read the
# criterion at 1.105 periods (40 ms), where it lands within 2 % of the exact boundary.
analysis:
  time_step: 0.001
  end_time: 0.018
  compare_time: 0.015
  modes: 9
  lambda_sweep: {start: 30000.0, stop: 50000.0, step: 2500.0}   # N
  alpha_study_deg: [1.0, 2.0, 5.0]

# What `launchdiv montecarlo` draws (docs/vehicle-config.md, `uncertainty`); every other command
# ignores this section. Structure and loads only: the panel solve stays shared, a sample costs
# milliseconds. Drawing geometry or flight.mach makes every sample solve its own panels.
uncertainty:
  parameters:
    # The motor case, one 2024-T3 tube: E ±2 % and the wall 2.5 ± 0.1 mm (I ∝ t) move all its
    # spans together, σ ≈ 5 %.
    - field: structure.flexural_rigidity
      elements: [3, 4, 5, 6, 7, 8]
      name: motor_case_EI
      scale: {distribution: normal, sigma: 0.05}
    # The glass-fibre payload and nose spans: a lay-up is known less well than a drawn tube.
    - field: structure.flexural_rigidity
      elements: [0, 1]
      name: payload_EI
      scale: {distribution: normal, sigma: 0.08}
    # The separation joint (span 2): bolted-joint stiffness, known to ±20 % at best.
    - field: structure.flexural_rigidity
      elements: [2]
      name: joint_EI
      scale: {distribution: uniform, low: 0.8, high: 1.2}
    # Every lumped mass ±3 % on its own (weighing and the lumping of the parts).
    - field: structure.stations.mass
      per_element: true
      scale: {distribution: uniform, low: 0.97, high: 1.03}
    # The propellant density (HTPB/AP 1750 ± 15 kg/m³) moves every grain segment together.
    - field: structure.stations.mass
      elements: [3, 4, 5, 6, 7, 8, 9]
      name: propellant_density
      scale: {distribution: normal, sigma: 0.0086}
    - field: structure.stations.rotary_inertia
      scale: {distribution: normal, sigma: 0.05}
    # The panel method against Barrowman and the flight data of similar vehicles: C_Nα ±5 %,
    # the centre of pressure ±2 cm (an eighth of a calibre).
    - field: loads.cn_alpha
      scale: {distribution: normal, sigma: 0.05}
    - field: loads.x_cp
      shift: {distribution: normal, sigma: 0.02, low: -0.06, high: 0.06}   # m, aft +
    # The dynamic pressure of the operating point (the speed and the air density): ±10 %.
    - field: flight.reference_lambda
      scale: {distribution: lognormal, sigma: 0.1}
  correlations:
    # Fin lift above the estimate raises C_Nα and moves the centre of pressure aft.
    - between: [loads.cn_alpha, loads.x_cp]
      coefficient: 0.5
