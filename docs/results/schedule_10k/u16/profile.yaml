# Experiment 10 (#14): the schedule the completed study selects (16 update rounds per episode, on seeds 0-2
# at 2000 episodes, docs/results/schedule) at full scale on Experiment 8's seeds 200-204, 10 000 episodes, the
# main six, on the native QNN kernel; paired by seed with Experiment 8's 1 and 4 rounds (schedule_10k/u1, u4).
# It runs in parts, each finishing within a session, on the qmacn_ros of commit e183a1b (identical to 3512466's):
#   part 1 (2026-12-19 18:47-20:45): qmacn, qmacn_dual (this profile without qmacn_state, qmacn_action; its
#   cmarl and random runs were stopped at 4 % and resumed in part 2a);
#   part 2a (2026-12-19 21:41-22:21, same folder): cmarl, random;
#   part 2b (2026-12-19 22:21-00:13, same folder, the main six): qmacn_state, qmacn_action.
#   part 3 (2026-12-20 00:30-, same folder, run with the main six + the five controls of the u16 profile's
#   final form; stopped at 2 % when the session ended and resumed at 00:53 from its checkpoints):
#   cmarl_quantum_critic (finished 01:57), qmacn_mlp_critic and qmacn_constant_critic (03:10), then
#   stopped when that session ended and resumed in the next (2026-12-20 03:53, from the checkpoints):
#   mlp_bounded and cmarl_w64 (finished 04:52).
#   To grow it: qmacn-results unpack docs/results/schedule_10k/u16 DIR, then
#   qmacn-experiment --config docs/results/schedule_10k/u16/profile.yaml --out DIR --jobs 2.
env:
  world:
    width_m: 3000.0
    height_m: 3000.0
    n_uavs: 4
    n_users: 25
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
  updates_per_episode: 16
  update_scheme: per_agent
  critic_loss_reduction: mean
  target_network: false
  target_update_period: 100
  grad_clip_norm: 0.0
  bootstrap_on_truncation: true
  parallel_episodes: 8
  checkpoint_every: 200
  classical_hidden: 0
  classical_hidden_layers: 1
  torch_threads: 1
experiment:
  episodes: 10000
  seeds: 5
  seed_base: 200
  benchmarks:
  - qmacn
  - cmarl
  - random
  - qmacn_state
  - qmacn_action
  - qmacn_dual
  - qmacn_mlp_critic
  - qmacn_constant_critic
  - cmarl_quantum_critic
  - mlp_bounded
  - cmarl_w64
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
    n_users: 25
    hidden_sweep:
    - 2
    - 64
    learning_rates:
    - 0.01
    inference_episodes: 2
    learning_starts: 32
    parallel_episodes: 2
