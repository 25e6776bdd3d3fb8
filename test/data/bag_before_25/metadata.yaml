rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - bag_before_25_0.mcap
  - bag_before_25_1.mcap
  duration:
    nanoseconds: 550000000
  starting_time:
    nanoseconds_since_epoch: 1000000000
  message_count: 56
  topics_with_message_count:
  - topic_metadata:
      name: /fleet/uav_states
      type: qmacn_msgs/msg/UavState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_cc7ac2c2f020d7d4f5d2fb532f1155163fcb3b1fcf941dde0d8295019b336f81
    message_count: 30
  - topic_metadata:
      name: /fleet/users
      type: qmacn_msgs/msg/UserStates
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_c10a18f162771f33dbdf59cee107bff36d218de08f8bcbf27d16e57a2d3e9501
    message_count: 15
  - topic_metadata:
      name: /fleet/experience
      type: qmacn_msgs/msg/Experience
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_21461162098eaca80014de645aea8c979f06855bc7ecbf63e80e959fb3d299a9
    message_count: 8
  - topic_metadata:
      name: /fleet/episode_metrics
      type: qmacn_msgs/msg/EpisodeMetrics
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 100
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_c89943f9e64c2b5a60d9a28a10405ae822638e3eeb55b32d08478849c83b89b1
    message_count: 3
  compression_format: ''
  compression_mode: ''
  files:
  - path: bag_before_25_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1000000000
    duration:
      nanoseconds: 300000000
    message_count: 31
  - path: bag_before_25_1.mcap
    starting_time:
      nanoseconds_since_epoch: 1310000000
    duration:
      nanoseconds: 240000000
    message_count: 25
  custom_data:
    writer: qmacn_ros.bag.BagWriter
  ros_distro: jazzy
