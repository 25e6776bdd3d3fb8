# ROS 2 parameters of the fleet's nodes (ros2 run qmacn_ros <node> --ros-args --params-file config/fleet.yaml).
# Each node validates its parameters (qmacn_ros/fleet/settings.py) and names the one it rejects.
# `profile: ""` is the embedded default profile (share/qmacn_ros/config/default.yaml).
# Agents run in the namespaces /fleet/uav_<m> (scripts/fleet.sh), hence the wildcard key; uav_id is
# given per agent on the command line (-p uav_id:=<m>).
sim:
  ros__parameters:
    executor: events               # events (C++ EventsExecutor) | single_threaded (docs/fleet.md)
    authenticate: true             # signed messages (docs/fleet.md "Authentication"); false only explicitly
    key_dir: ""                    # the fleet's keys (qmacn-keys DIR); fleet.sh makes them in <run>/keys
    profile: ""
    seed: 0
    training_episodes: 3
    inference_episodes: 1
    max_steps_per_episode: 0       # 0 = the profile's (180 steps of 10 s)
    move_timeout_s: 1.0            # a missing move hovers after this wait
    startup_timeout_s: 120.0       # wait this long for every agent and the learner before step 0
    startup_settle_s: 1.0          # once every peer is seen, let the other endpoints match too
    wait_for_learner: true
    wait_for_recorder: false       # fleet.sh sets it when it records
    sync: episode                  # episode: episode e+1 starts on the learner's parameters after e | async
    sync_timeout_s: 30.0           # then start anyway (a dead learner or agent), logged and counted
    max_steps_ahead: 20            # recorder backpressure: at most this many steps ahead of the bag
    recorder_timeout_s: 20.0       # a recorder silent this long no longer holds the fleet back (fleet.sh
                                   # restarts a dead one within seconds: the sim waits for it)
    episode_pause_s: 0.0
    step_period_s: 0.0             # 0 = lockstep as fast as the agents answer
    publish_markers: true
    summary_path: ""
    shutdown_when_done: true
    diagnostics_period_s: 1.0      # /diagnostics every this many s of wall time (docs/fleet.md "Diagnostics")
    diagnostics_timeouts_warn: 1   # "sim: uav_<m> agent" WARN after this many consecutive move timeouts,
    diagnostics_timeouts_error: 3  # ERROR after this many
    diagnostics_move_wait_error_s: 10.0  # ERROR while the open step has waited this long for its move
    diagnostics_sync_warn_s: 10.0  # "sim: sync" WARN while an episode boundary has waited this long
    diagnostics_held_warn_s: 5.0   # "sim: backpressure" WARN while the recorder has held a step this long
/**/agent:
  ros__parameters:
    executor: events               # events (C++ EventsExecutor) | single_threaded (docs/fleet.md)
    authenticate: true             # signed messages (docs/fleet.md "Authentication"); false only explicitly
    key_dir: ""                    # the fleet's keys (qmacn-keys DIR); fleet.sh makes them in <run>/keys
    profile: ""
    algo: qmacn                    # the learner's (fleet.sh --algo): the initial actor; a packet may switch it
    seed: 0                        # same seed as the learner: identical initial actors (version 0)
    torch_threads: 1
    move_readers: 1                # readers the first move waits for: the sim (fleet.sh: 2 with the recorder)
    move_readers_wait_s: 2.0       # the longest that wait (then logged and the move sent)
    diagnostics_period_s: 1.0      # /diagnostics every this many s of wall time
    diagnostics_latency_warn_ms: 250.0    # WARN when an answer (observation in, move out) took this long
    diagnostics_latency_error_ms: 1000.0  # ERROR when one took this long
learner:
  ros__parameters:
    executor: events               # events (C++ EventsExecutor) | single_threaded (docs/fleet.md)
    authenticate: true             # signed messages (docs/fleet.md "Authentication"); false only explicitly
    key_dir: ""                    # the fleet's keys (qmacn-keys DIR); fleet.sh makes them in <run>/keys
    profile: ""
    algo: qmacn                    # any of qmacn_ros/learning/algorithms.py ALGORITHMS (fleet.sh --algo)
    seed: 0
    checkpoint_path: ""            # fleet.sh sets runs/<run>/learner.pt
    policy_file: ""                # fly this policy file/checkpoint (fleet.sh --policy); "" = the seed's actors
    resume: true
    publish_every_updates: 1       # K
    checkpoint_every_updates: 1    # every training episode: a restarted learner loses nothing it trained
    learning_starts: 180           # one episode (the profile's 1000 needs ~6 episodes)
    updates_per_episode: 0         # 0 = the profile's
    training_episodes: -1          # fleet.sh sets --training: the buffer holds what the run trains on; -1 = profile's
    torch_threads: 1
    diagnostics_period_s: 1.0      # /diagnostics every this many s of wall time
recorder:                          # read when the recorder is started with --params-file config/fleet.yaml
  ros__parameters:
    flush_interval_s: 1.0          # longest time between flushes: what a SIGKILLed recorder loses at most
    flush_bytes: 1048576           # flush once this many message bytes are pending
    fsync: false                   # fsync every flush (durable against a power cut, slow)
    compression: zstd              # MCAP chunk compression: zstd | none (docs/recording.md "Compression")
    max_file_bytes: 0              # split the bag into files of at most this size; 0 = never
    max_file_duration_s: 0.0       # split when a file would span longer; 0 = never
    diagnostics_period_s: 1.0      # /diagnostics every this many s of wall time
    diagnostics_flush_warn_s: 5.0  # WARN when the bag was last flushed this long ago
foxglove_bridge:                   # the live view (fleet.sh --foxglove [PORT]; docs/fleet.md "Live view in Foxglove")
  ros__parameters:
    host: 127.0.0.1                # loopback: only this host's Foxglove app connects; 0.0.0.0 = every interface
    port: 8765                     # ws://host:port (Foxglove: Open connection, Foxglove WebSocket); 0 = any free
    topics: ""                     # comma-separated: forward only these; "" = every topic with a publisher
    exclude: /parameter_events     # comma-separated topics never forwarded
    discovery_period_s: 1.0        # look for new topics this often
