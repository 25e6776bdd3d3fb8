# qmacn-hardware eval as the finite-shot study (issue 28 item 2; docs/quantum.md "Finite shots"): the
# trained actors' expectations estimated from S shots, S in {16, 64, 256, 1024, 8192}, against exact,
# on the offline evaluation's episodes (paired). No device, no engine noise: shots alone.
#   qmacn-hardware eval --config config/shots.yaml --out docs/results/shots [--policy RUN_DIR ...]
eval:
  policies: [policies/qmacn_default.pt]
  episodes: 100
  batch: 100
  shots: 1024
  shots_sweep: [16, 64, 256, 8192]
  depolarizing: []
  amplitude_damping: []
  readout_error: []
  devices: []
  seed: 0
