# qmacn-hardware eval as the device/engine-noise study of Experiment 12's 20 trained QMACN fleets (issue 28
# item 3; docs/quantum.md "The 20 seeds on devices"): per fleet, greedy episodes with the actors' <O> from
# exact, the exact circuit with S = 1024 shots, the engine's depolarizing noise at two strengths that
# bracket the devices' two-qubit errors (Fez 3.8e-3, Sherbrooke 7.5e-3), one readout error and both fake
# devices (calibrated noise, S = 1024 shots); paired per episode within a fleet, CI across the 20 fleets.
# The cost is mostly per step (one Aer or density-matrix call per actor and step, ~0.1-0.2 s CPU even for
# 2 episodes side by side), not per episode: ~8-9 CPU minutes per fleet here.
#   qmacn-hardware eval --config config/hardware_20seeds.yaml --resume --out DIR --policy RUN_DIR ...
eval:
  policies: [policies/qmacn_default.pt]   # replaced by --policy (the 20 checkpoints)
  episodes: 8                             # per fleet and backend: the 20 fleets carry the CI
  batch: 8
  shots: 1024
  depolarizing: [0.003, 0.01]
  amplitude_damping: []
  readout_error: [0.03]
  devices: [fake_sherbrooke, fake_fez]
  idle_noise: true
  optimization_level: 3
  seed: 0
