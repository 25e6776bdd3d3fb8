# qmacn-hardware (qmacn_ros/experiments/hardware_*.py; docs/quantum.md "On hardware terms"):
# the trained actors' expectations taken from simulated hardware backends, and the hardware cost.
eval:
  policies: [policies/qmacn_default.pt]   # policy files, checkpoints (final.pt) or run folders
  episodes: 40                            # greedy episodes per policy and backend (40: what fits in ~15 min of one core)
  batch: 40                               # episodes side by side: one Aer call per actor and step
  shots: 1024                             # shots per execution (engine shots backend and the devices)
  depolarizing: [0.001, 0.003, 0.01, 0.03]  # engine: depolarizing p after every gate
  amplitude_damping: []                   # engine: amplitude damping gamma after every gate
  readout_error: [0.01, 0.03]             # engine: bit-flip probability of each measured qubit
  devices: [fake_sherbrooke, fake_fez]    # IBM Eagle r3 (ECR) and Heron r2 (CZ) snapshots, calibrated noise
  idle_noise: true                        # thermal relaxation while a qubit waits (ALAP-scheduled delays)
  optimization_level: 3
  seed: 0
cost:
  profiles: [config/default.yaml, config/scale16.yaml]   # each one's actor and critic (4 and 16 UAVs)
  devices: [fake_sherbrooke, fake_fez]
  shots: 1024
  optimization_level: 3
  seed: 0
