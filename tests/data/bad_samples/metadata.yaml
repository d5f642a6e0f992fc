rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    slosh.faults: '[{"t_s": 2.0, "topic": "pose", "fault": "NaN in position.y"}, {"t_s":
      2.5, "topic": "twist", "fault": "NaN in angular.x"}, {"t_s": 3.0, "topic": "twist",
      "fault": "+Inf in linear.y"}, {"t_s": 4.0, "topic": "pose", "fault": "zero quaternion"},
      {"t_s": 4.5, "topic": "pose", "fault": "non-unit quaternion (norm 1.5)"}, {"t_s":
      6.0, "topic": "both", "fault": "stamp 0.1 s backwards"}, {"t_s": 7.0, "topic":
      "both", "fault": "stamp duplicated"}, {"t_s": 8.0, "topic": "both", "fault":
      "gap until 9.5 s"}, {"t_s": 12.0, "topic": "both", "fault": "stamps jump back
      10 s and continue"}, {"t_s": 14.0, "topic": "twist", "fault": "roll-rate spike
      5 rad/s"}]'
    slosh.motion: '{"t0_s": 1800000000, "rate_hz": 50.0, "ramp_s": 6.866869188174411,
      "frames": "odom -> base_link (twist in base_link)", "roll_amplitude_deg": 1.0,
      "roll_frequency_rad_s": 1.83, "duration_s": 20.0}'
  duration:
    nanoseconds: 20000000000
  files:
  - duration:
      nanoseconds: 20000000000
    message_count: 1852
    path: bad_samples.mcap
    starting_time:
      nanoseconds_since_epoch: 1800000000000000000
  message_count: 1852
  relative_file_paths:
  - bad_samples.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1800000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 926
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
  - message_count: 926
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
