# Parameters of every launchdiv node, loadable with
#   <node> --ros-args --params-file config/params.yaml
# (each node reads its own section; the recorder's section is used by recorder_node).
# Units: SI; angles in degrees where the name says _deg. Ranges are enforced by the nodes'
# parameter descriptors: a value outside them is refused with a reason (see docs/interfaces.md).
# An empty `config` means the sample vehicle shipped with the package.
# One source of truth: a value the vehicle file holds (flight.mach, flight.alpha_deg,
# flight.reference_lambda, analysis.*) is NOT repeated here. Its key stays, set to the
# "from the vehicle file" marker (.nan for a number, [] for a list, 0 for a count, "" for a
# choice); the node
# resolves it when it loads its config and logs the value it took. Put a number in its place
# only to override the vehicle file; the ranges below then apply.

panel_loads_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    config: ""             # vehicle YAML (read-only)
    mach: .nan             # from the vehicle file (flight.mach); override: a Mach number an aero method covers (re-solves)
    resolution: default    # panel mesh resolution
    aero_coupling: ""      # from the vehicle file (analysis.aero_coupling); override: strip, or panel (also publish the modes' panel-coupled matrices; read-only)

modal_basis_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    config: ""             # vehicle YAML (read-only)
    mode_count: 0          # from the vehicle file (analysis.modes); override: 2 … degrees of freedom

structural_response_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    config: ""             # vehicle YAML (read-only): d_ref, A_ref
    lambda_values: []      # from the vehicle file (analysis.lambda_sweep); override: λ = q·A_ref, N (> 0, ≤ 1e9)
    alpha_deg: .nan        # from the vehicle file (flight.alpha_deg); override: non-zero, −20 … 20 deg
    time_step: .nan        # from the vehicle file (analysis.time_step); override: Δt, 1e-7 … 1 s
    end_time: .nan         # from the vehicle file (analysis.end_time); override: Δt … 100 s
    compare_time: .nan     # from the vehicle file (analysis.compare_time); override: 0 … end_time s
    reference_lambda: .nan # from the vehicle file (flight.reference_lambda); override: λ_ref, N
    method: averaged       # averaged (loads averaged over each step, default), held (the paper's held loads) or exact (matrix exponential)
    real_time_factor: 0.0  # 0 = as fast as possible, 1 = wall-clock pace: 0 … 1000
    alpha_study: false     # also run the α study (one-run sweeps before the λ sweep)
    alpha_study_deg: []    # from the vehicle file (analysis.alpha_study_deg); α-study runs, deg
    autostart: false       # start a sweep once the inputs are in (else call ~/start)
    required_readers: [divergence_monitor_node]  # node names whose subscriptions on run_info, state and the auth topic must be matched before a sweep starts (read-only)
    sweep_tag: ""          # suffix of every sweep id (empty: a uuid4 of the node)
    aero_coupling: ""      # from the vehicle file (analysis.aero_coupling); override: strip, or panel (wait for the panel-coupled matrices; read-only)
    observers: [divergence_monitor_node, recorder]  # at least one of these must be subscribed to the state stream before a sweep starts (read-only; []: no such rule)
    publish_clock: false   # publish every sample's stamp on /clock, for a graph on use_sim_time (read-only)

divergence_monitor_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    stale_timeout: 2.0     # s without samples before a run (and its sweep) is STALE: 0.01 … 3600
    sweep_tag: ""          # follow only sweeps whose id holds this (empty: every sweep)

viz_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    config: ""             # vehicle YAML (read-only)
    resolution: default    # panel mesh preset of the surface view (read-only)
    mach: .nan             # from the vehicle file (flight.mach); override: Cp view, a Mach number an aero method covers
    alpha_deg: .nan        # from the vehicle file (flight.alpha_deg); override: −20 … 20 deg
    exaggeration: 50.0     # display scale of the deflection on the deformed axis
    decimation: 1          # publish the deformed axis every n-th state sample

flight_plan_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    config: ""             # vehicle YAML (read-only)
    trajectory: ""         # trajectory CSV (read-only); empty: the sample's flight
    points: 12             # about this many envelope flight times: 2 … 2000 (read-only)
    resolution: coarse     # panel mesh resolution of the envelope's loads (read-only)
    mach_step: 0.1         # spacing of the envelope's Mach grid: 0.01 … 0.5 (read-only)
    real_time_factor: 0.0  # telemetry pace, × real time; 0 = as fast as possible: 0 … 1000 (read-only)
    play_telemetry: true   # play the trajectory as telemetry after the envelope (read-only; false in flight: the vehicle's telemetry feeds the topic)
    telemetry_readers: [flight_margin_node, recorder]  # node names whose telemetry subscription is waited for (at most 30 s) before playing (read-only)

flight_margin_node:
  ros__parameters:
    flush_readers: []      # node names that must have every message this node published before it stops, waited for at most 10 s (read-only; launchdiv run and the launch file set [recorder])
    alarm_threshold: 0.5   # the alarm turns on when the live margin λ_div/λ − 1 falls below this fraction: −1 … 1e6
    telemetry_timeout: 1.0 # s of wall time without valid telemetry before the margin is STALE: 0.01 … 3600

recorder:
  ros__parameters:
    out_dir: ""            # bag directory, must not exist (read-only); empty: rosbag2_<UTC>
    topic_prefix: ""       # record topics under this fully qualified prefix (read-only); empty: <namespace>/launchdiv
    flush_period_s: 0.5    # 0.05 … 1.0
    compression: lz4       # lz4, zstd or none (read-only)
