# Experiment 11 (#27 item 6): QMACN at 16 UAVs (100 users, config/scale16.yaml's world), 5 fresh seeds
# (500-504, used by no earlier experiment), 2500 episodes, the paper's schedule (1 update round per episode),
# native QNN kernel: QMACN with the paper's full critic input, QMACN with the fixed-size uav_summary critic
# input (benchmark qmacn_summary: training.critic_input uav_summary, critic_summary_bins 3), CMARL (parameter-
# matched to QMACN with the full input) and the random walk.
# config/scale16.yaml resolved (kernel native) with the experiment section below and checkpoint_every 500
# (a resume checkpoint holds the replay buffer: PLAN.md). The claims, their tests, margin and correction
# families were committed before the first run started: claims.yaml in this folder; the plan, the episode
# count and its cost arithmetic: ../PLAN.md.
env:
  world:
    width_m: 6000.0
    height_m: 6000.0
    n_uavs: 16
    n_users: 100
    altitude_m: 100.0
    episode_s: 1800.0
    step_s: 10.0
    observation_range_m: 1500.0
  uav:
    speed_mps: 20.0
    mass_kg: 1.375
    gravity_mps2: 9.81
    rotor_radius_m: 0.4
    rotor_disc_area_m2: 0.503
    rotor_solidity: 0.05
    blade_angular_velocity_rad_s: 300.0
    air_density_kg_m3: 1.225
    mean_induced_velocity_mps: 4.03
    fuselage_drag_ratio: 0.6
    profile_drag_coefficient: 0.012
    induced_power_correction: 0.1
    battery_mah: 5870.0
    battery_v: 15.2
    service_ceiling_m: 6000.0
    initial_charge:
    - 0.9
    - 1.0
  channel:
    carrier_ghz: 60.0
    path_loss_exponent: 2.0
    tx_power_dbm: 24.0
    max_gain_dbi: 19.0
    beamwidth_az_deg: 10.0
    beamwidth_el_deg: 10.0
    rx_gain_dbi: 3.0
    bandwidth_hz: 2160000000.0
    noise_psd_dbm_hz: -174.0
    noise_extra_db: 15.0
    interference_rx_gain: true
    mcs_sensitivity_dbm:
    - -78.0
    - -68.0
    - -66.0
    - -65.0
    - -64.0
    - -63.0
    - -62.0
    - -61.0
    - -59.0
    - -55.0
    - -54.0
    - -53.0
    mcs_rate_mbps:
    - 27.5
    - 385.0
    - 770.0
    - 962.5
    - 1155.0
    - 1540.0
    - 1925.0
    - 2310.0
    - 2502.5
    - 3080.0
    - 3850.0
    - 4620.0
  traffic:
    class_probabilities:
    - 0.3333333333333333
    - 0.3333333333333333
    - 0.3333333333333333
    video_rate_mbps:
    - 500.0
    - 2500.0
    gaming_rate_mbps:
    - 50.0
    - 500.0
    web_rate_mbps:
    - 10.0
    - 100.0
    w_a: 0.01
    w_b: 1024.0
    w_c: 1.0
    w_d: 1.0
  noise:
    state_noise: false
    action_noise: false
    regime: paper
    state_model: generalized_cauchy
    action_model: weibull_rose
    gps_k: 0.2
    gps_v: 40.0
    gps_sigma2: 0.22
    gps_unit_m: 5.0
    wind_scale_mps: 10.97
    wind_shape: 2.29
    wind_rose:
    - 3.597152
    - 3.948682
    - 5.167395
    - 7.000154
    - 8.364547
    - 6.43485
    - 8.643194
    - 11.77051
    - 15.15757
    - 14.73792
    - 10.01205
    - 5.165975
    wind_coupling: 0.1
    strong:
      gps_unit_m: 30.0
      wind_coupling: 1.0
  reward:
    weight: 0.01
    overlap_form: one_minus_tau
  normalize:
    state_order: canonical
actor:
  qubits: 4
  layers: 3
  encoding: rx
  input_scale: 3.141592653589793
  beta: 3.0
  entangler: cu3
  gradient: autograd
  precision: complex64
  shots: 0
  depolarizing: 0.0
  amplitude_damping: 0.0
  readout_error: 0.0
  init_scale: 3.141592653589793
  kernel: native
critic:
  qubits: 4
  layers: 1
  encoding: rx
  input_scale: 0.1
  beta: 10.0
  entangler: cu3
  gradient: autograd
  precision: complex64
  shots: 0
  depolarizing: 0.0
  amplitude_damping: 0.0
  readout_error: 0.0
  init_scale: 3.141592653589793
  kernel: native
training:
  buffer_capacity: 50000
  batch_size: 32
  gamma: 0.98
  reward_scale: auto
  lr_actor: 0.001
  lr_critic: 0.00025
  epsilon_init: 0.275
  epsilon_min: 0.01
  epsilon_decay: 5.0e-05
  epsilon_decay_unit: step
  action_selection: argmax
  learning_starts: 1000
  updates_per_episode: 1
  update_scheme: per_agent
  critic_loss_reduction: mean
  target_network: false
  target_update_period: 100
  grad_clip_norm: 0.0
  bootstrap_on_truncation: true
  parallel_episodes: 8
  checkpoint_every: 500
  classical_hidden: 0
  classical_hidden_layers: 1
  torch_threads: 1
  critic_input: full
  critic_summary_bins: 3
experiment:
  episodes: 2500
  seeds: 5
  seed_base: 500
  benchmarks:
  - qmacn
  - qmacn_summary
  - cmarl
  - random
  hidden_sweep: []
  learning_rates: []
  inference_episodes: 100
  inference_noise: dual
  static_placement: true
  final_fraction: 0.1
  smoothing: 50
  quick:
    episodes: 6
    seeds: 2
    episode_s: 300.0
    hidden_sweep:
    - 2
    - 64
    learning_rates:
    - 0.01
    inference_episodes: 2
    learning_starts: 32
    parallel_episodes: 2
    n_users: 100
