rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    slosh.motion: '{"t0_s": 1800000000, "rate_hz": 50.0, "ramp_s": 6.866869188174411,
      "frames": "odom -> base_link (twist in base_link)", "hs_m": 2.5, "tp_s": 7.0,
      "gamma": 3.3, "seed": 20261213, "n_components": 200, "w_range_rad_s": [0.3,
      3.0], "roll_natural_rad_s": 0.5, "roll_damping": 0.1, "sway_decay_depth_m":
      10.0, "duration_s": 120.0}'
  duration:
    nanoseconds: 120000000000
  files:
  - duration:
      nanoseconds: 120000000000
    message_count: 12002
    path: jonswap_roll_sway.mcap
    starting_time:
      nanoseconds_since_epoch: 1800000000000000000
  message_count: 12002
  relative_file_paths:
  - jonswap_roll_sway.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1800000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 6001
    topic_metadata:
      name: /platform/pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 6001
    topic_metadata:
      name: /platform/twist
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  version: 9
