# qmacn_ros profile: paper
# Sections: env (the world, qmacn_ros.env), actor and critic (the QNNs, qmacn_ros.quantum),
# training (CTDE, qmacn_ros.learning), experiment (qmacn-experiment).
env:
  # The paper's literal numbers (sections 4, 6-A, appendix A). DEGENERATE: at 2500 m the nadir Rx is
  # about -90 dBm, below MCS0's -78 dBm, so no user is ever served (qmacn-env-info warns).
  world:
    width_m: 6000.0
    height_m: 6000.0
    n_uavs: 4
    n_users: 25
    altitude_m: 2500.0
    episode_s: 1800.0
    step_s: 10.0
    observation_range_m: 3000.0  # D_th is not given; half the map
  uav:
    speed_mps: 20.0
    mass_kg: 1.375
    battery_mah: 5870.0
    battery_v: 15.2
    initial_charge: [1.0, 1.0]
  noise:
    state_noise: false
    action_noise: false
    gps_k: 0.2
    gps_v: 40.0
    gps_sigma2: 0.22
    gps_unit_m: 1.0              # z read literally in metres
    wind_scale_mps: 10.97
    wind_shape: 2.29
    wind_coupling: 1.0           # a_real = a_ideal + n_a taken literally: full wind drift
  reward:
    weight: 0.01
    overlap_form: tau            # Eq. (reward) as printed
actor: {}
critic: {}
training: {}
experiment: {}
