# qmacn_ros profile: default
# Sections: env (the world, qmacn_ros.env), actor and critic (the QNNs, qmacn_ros.quantum),
# training (CTDE, qmacn_ros.learning), experiment (qmacn-experiment), geodetic_origin (the map on the Earth).
env:
  # The world (qmacn_ros.env, docs/environment.md). Non-degenerate profile: the paper's 60 GHz link,
  # UAV and noise models, on a 3 km map at 100 m altitude (the paper's 6 km / 2500 m serve nobody).
  world:
    width_m: 3000.0
    height_m: 3000.0
    n_uavs: 4
    n_users: 25
    altitude_m: 100.0            # MCS0 footprint radius ~618 m; nadir Rx -62.1 dBm (MCS6, 1540 Mbps)
    episode_s: 1800.0            # T = 30 min
    step_s: 10.0                 # 180 steps, a move is 200 m (1/3 of the footprint radius)
    observation_range_m: 1500.0  # D_th > 2 footprint radii: every UAV whose footprint can overlap
  uav:                           # Table UAV (DJI Phantom 4 Pro v2), typos corrected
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
    initial_charge: [0.9, 1.0]   # a full-speed episode needs 95.4 % of a battery: energy binds
  channel:                       # appendix A, IEEE 802.11ad
    carrier_ghz: 60.0
    path_loss_exponent: 2.0
    tx_power_dbm: 24.0
    max_gain_dbi: 19.0
    beamwidth_az_deg: 10.0
    beamwidth_el_deg: 10.0
    rx_gain_dbi: 3.0
    bandwidth_hz: 2.16e+9
    noise_psd_dbm_hz: -174.0
    noise_extra_db: 15.0
    interference_rx_gain: true
  traffic:                       # Eq. (quality), kappa in Mbps
    class_probabilities: [0.3333333333333333, 0.3333333333333333, 0.3333333333333333]
    video_rate_mbps: [500.0, 2500.0]
    gaming_rate_mbps: [50.0, 500.0]
    web_rate_mbps: [10.0, 100.0]
    w_a: 0.01
    w_b: 1024.0
    w_c: 1.0
    w_d: 1.0
  noise:                         # section 4-C; switches set per experiment (with_noise)
    state_noise: false
    action_noise: false
    regime: paper                # paper: the values below; strong: gps_unit_m and wind_coupling from strong:
    state_model: generalized_cauchy   # registered models (qmacn_ros.env.noise.NOISE_MODELS)
    action_model: weibull_rose
    gps_k: 0.2
    gps_v: 40.0
    gps_sigma2: 0.22
    gps_unit_m: 5.0              # z in units of 5 m: 5 m RMS per axis, impulsive outliers
    wind_scale_mps: 10.97
    wind_shape: 2.29
    wind_coupling: 0.1           # 10 % of the wind velocity is uncompensated drift
    strong:                      # regime "strong" (issue 14; docs/environment.md "Noise regimes")
      gps_unit_m: 30.0           # 30 m RMS per axis, same generalized-Cauchy shape (median 0.54 m, p99 79 m)
      wind_coupling: 1.0         # the whole wind displacement (mean 97 m per 10 s step)
  reward:
    weight: 0.01                 # w_c
    overlap_form: one_minus_tau  # (1 - tau); "tau" is the paper's literal Eq. (reward)
  normalize:                     # the networks' input (qmacn_ros.env.normalize)
    state_order: canonical       # each UAV's c and q rows sorted: the state up to a relabelling of the
                                 # users; the critics fit V so (scripts/critic_check.py, docs/training.md)
actor:
  # Quantum actor (qmacn_ros.quantum, docs/quantum.md): 4 qubits, 3 re-uploading layers over the
  # 7-dim observation (2 chunks) = 6 blocks of U3 + CU3 ring: 144 parameters.
  qubits: 4
  layers: 3
  encoding: rx
  input_scale: 3.141592653589793
  beta: 3.0            # beta_a of Eq. (obs:actor): logits in [-3, 3]
  entangler: cu3
  gradient: autograd   # or parameter_shift (Eq. param-shift, exact, slower)
  precision: complex64
  shots: 0             # 0 = exact expectations
  depolarizing: 0.0
  amplitude_damping: 0.0
  kernel: auto         # native C kernel where gcc builds it, else torch (docs/quantum.md)
critic:
  # Quantum centralized critic: 4 qubits, 1 layer over the 200-dim state (50 chunks) = 50 blocks:
  # 1200 parameters, readout Z0.
  qubits: 4
  layers: 1
  encoding: rx
  # 0.1 rad per unit input (not pi): with pi every binary c_mn flips a qubit fully and V is a scrambled
  # function of the state that does not fit V (docs/quantum.md, "Critic trainability").
  input_scale: 0.1
  beta: 10.0           # beta_c of Eq. (obs:critic): values in [-10, 10]
  entangler: cu3
  gradient: autograd
  precision: complex64
  shots: 0
  depolarizing: 0.0
  amplitude_damping: 0.0
  kernel: auto
training:
  # CTDE training (qmacn_ros.learning, docs/training.md). Table "Experimental setup" values; the
  # choices the paper leaves open are explicit here (see docs/training.md for each one).
  buffer_capacity: 50000       # |D|
  batch_size: 32               # |B|
  gamma: 0.98
  reward_scale: auto           # the critic fits V of c*r, c = beta_c (1 - gamma) / r_max (env.bounds): every return fits in +-beta_c
  lr_actor: 0.001              # Adam
  lr_critic: 0.00025           # Adam
  epsilon_init: 0.275
  epsilon_min: 0.01
  epsilon_decay: 0.00005       # "annealing epsilon", per environment step (epsilon_decay_unit)
  epsilon_decay_unit: step     # step (literal: floor reached after ~29 episodes of 180 steps) or episode
  action_selection: argmax     # section 5-B: the action of largest probability (or: sample)
  learning_starts: 1000        # "D is full enough": transitions before the first update
  updates_per_episode: 1       # update rounds (Alg. 1 lines 13-17) after each episode
  update_scheme: per_agent     # Alg. 1: for each UAV m a mini-batch, a critic step, an actor-m step (or: joint)
  critic_loss_reduction: mean  # Eq. (l_critic) sums; the mean only rescales the step for Adam
  target_network: false        # the paper has none: V(s') from the critic itself, held constant
  target_update_period: 100
  grad_clip_norm: 0.0          # 0 = no clipping (the paper mentions none)
  bootstrap_on_truncation: true  # the 30-min limit is a truncation: bootstrap V(s') there
  parallel_episodes: 8         # episodes simulated side by side (batched env)
  checkpoint_every: 200        # episodes between resume checkpoints
  classical_hidden: 0          # CMARL width; 0 = match the QNN parameter counts (section 6-A)
  classical_hidden_layers: 1
  torch_threads: 1
experiment:
  # qmacn-experiment (qmacn_ros.experiments, docs/training.md "Experiment").
  episodes: 10000              # training epochs per run (one epoch = one episode)
  seeds: 5
  seed_base: 0
  benchmarks: [qmacn, qmacn_state, qmacn_action, qmacn_dual, cmarl, random]
  hidden_sweep: [1, 2, 4, 8, 16, 32, 64, 128]   # Fig. with_classical_NN (CMARL, ideal env)
  learning_rates: [0.01, 0.0001]               # Fig. lr: actor rates besides training.lr_actor
  inference_episodes: 100
  inference_noise: dual
  static_placement: true       # k-means reference (not in the paper)
  final_fraction: 0.1          # last 10 % of the episodes give the "final" values of the tables
  smoothing: 50
  quick:                       # --quick: a smoke test of the whole pipeline, not a result
    episodes: 6
    seeds: 2
    episode_s: 300.0
    n_users: 25
    hidden_sweep: [2, 64]
    learning_rates: [0.01]
    inference_episodes: 2
    learning_starts: 32
    parallel_episodes: 2
geodetic_origin:
  # Where the map frame's (0, 0, 0), the south-west corner of the map at ground level, lies on WGS-84:
  # only for the sim's sensor_msgs/NavSatFix (docs/fleet.md "Standard topics"); outside the env digest.
  # The paper names no site: Horns Rev 1, where the action noise's wind data was measured (a placeholder).
  latitude_deg: 55.52972
  longitude_deg: 7.90611
  altitude_m: 0.0              # of the ground above the WGS-84 ellipsoid (add the geoid height for sea level)
