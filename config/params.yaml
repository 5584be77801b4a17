# Parameters of every launchdiv node, loadable with
#   <node> --ros-args --params-file config/params.yaml
# (each node reads its own section; the recorder's section is used by recorder_node).
# Units: SI; angles in degrees where the name says _deg. Ranges are enforced by the nodes'
# parameter descriptors: a value outside them is refused with a reason (see docs/interfaces.md).
# An empty `config` means the sample vehicle shipped with the package.

panel_loads_node:
  ros__parameters:
    config: ""             # vehicle YAML (read-only)
    mach: 0.3              # free-stream Mach number, 0 … 0.99 (re-solves when changed)
    resolution: default    # panel mesh resolution

modal_basis_node:
  ros__parameters:
    config: ""             # vehicle YAML (read-only)
    mode_count: 9          # modes retained, rigid two included: 2 … degrees of freedom

structural_response_node:
  ros__parameters:
    config: ""             # vehicle YAML (read-only): d_ref, A_ref
    lambda_values: [6000.0, 6500.0, 7000.0, 7500.0, 8000.0, 8500.0, 9000.0, 9500.0, 10000.0,
                    10500.0, 11000.0, 11500.0, 12000.0]   # λ = q·A_ref of each run, N (> 0)
    alpha_deg: 5.0         # gust angle α0, deg: non-zero, −20 … 20
    time_step: 0.001       # Δt, s: 1e-7 … 1
    end_time: 0.018        # s: Δt … 100
    compare_time: 0.015    # t_compare of the slope criterion, s: 0 … end_time
    reference_lambda: 8000.0   # operating λ_ref, N, for the margin
    method: held           # held (the paper's held loads) or exact (matrix exponential)
    real_time_factor: 0.0  # 0 = as fast as possible, 1 = wall-clock pace: 0 … 1000
    alpha_study: false     # also run the α study (one-run sweeps before the λ sweep)
    alpha_study_deg: [1.0, 2.0, 5.0]   # α-study runs (Fig. 5), deg, at the λ nearest λ_ref
    autostart: false       # start a sweep once the inputs are in (else call ~/start)
    wait_for_subscribers: 0   # a sweep starts once this many readers match state and run_info

divergence_monitor_node:
  ros__parameters:
    stale_timeout: 2.0     # s without samples before a run (and its sweep) is STALE: 0.01 … 3600

viz_node:
  ros__parameters:
    config: ""             # vehicle YAML (read-only)
    resolution: default    # panel mesh preset of the surface view (read-only)
    mach: 0.3              # Mach number of the Cp view: 0 … 0.95
    alpha_deg: 5.0         # incidence of the Cp view, deg: −20 … 20
    exaggeration: 50.0     # display scale of the deflection on the deformed axis
    decimation: 1          # publish the deformed axis every n-th state sample

recorder:
  ros__parameters:
    out_dir: ""            # bag directory, must not exist (read-only); empty: rosbag2_<UTC>
    topic_prefix: /launchdiv
    flush_period_s: 0.5    # 0.05 … 1.0
    compression: zstd      # zstd, lz4 or none (read-only)
