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
critic:
  # Quantum centralized critic: 4 qubits, 1 layer over the 200-dim state (50 chunks) = 50 blocks:
  # 1200 parameters, readout Z0.
  qubits: 4
  layers: 1
  encoding: rx
  input_scale: 3.141592653589793
  beta: 10.0           # beta_c of Eq. (obs:critic): values in [-10, 10]
  entangler: cu3
  gradient: autograd
  precision: complex64
  shots: 0
  depolarizing: 0.0
  amplitude_damping: 0.0
training: {}
experiment: {}
