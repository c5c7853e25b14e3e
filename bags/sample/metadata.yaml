rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  relative_file_paths:
  - sample_0.mcap
  starting_time:
    nanoseconds_since_epoch: 1797344551977314836
  duration:
    nanoseconds: 1089349161
  message_count: 407
  topics_with_message_count:
  - topic_metadata:
      name: /mtaps/action
      type: mtaps_interfaces/msg/Action
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 100\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n\
        \  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_a45e3d01b3afef1d4d3d9bda5edf43cbba54076f4aa55100d4823a5112f5a4d6
    message_count: 94
  - topic_metadata:
      name: /mtaps/transition
      type: mtaps_interfaces/msg/Transition
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 100\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n\
        \  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_bfe15c7b3092dfa58d4880955cb0917717846bbdcf5e9fbd2eabf08c71ea6243
    message_count: 94
  - topic_metadata:
      name: /mtaps/feedback
      type: mtaps_interfaces/msg/Feedback
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 100\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n\
        \  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_bfd8ef5d618eee0e3ecf9951e161a8c2b3fc3ca26feafd090241f1f70d6f6371
    message_count: 94
  - topic_metadata:
      name: /mtaps/teacher_events
      type: mtaps_interfaces/msg/TeacherEvent
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 1000\n  reliability: reliable\n\
        \  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness:\
        \ automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_5eb48c6ee0b06601fab2e0eb0579468379ee73be0b54dd3c35ea1ce1e3eeb275
    message_count: 4
  - topic_metadata:
      name: /mtaps/learner/status
      type: mtaps_interfaces/msg/LearnerStatus
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 10\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n\
        \  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_64492b29bc3b34a1996be40ca7524430c65466c24fb190b363fa9c7f51cbc6db
    message_count: 23
  - topic_metadata:
      name: /mtaps/env/info
      type: mtaps_interfaces/msg/EnvInfo
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 1\n  reliability: reliable\n\
        \  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness:\
        \ automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_71d143774ef12c326de6065ff838743fffb652a038835d13da234c8c35dc846b
    message_count: 1
  - topic_metadata:
      name: /mtaps/env/state
      type: mtaps_interfaces/msg/EnvState
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 1\n  reliability: reliable\n\
        \  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness:\
        \ automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_a26cceffd4ab2508e74632a450a5cd5292387c4bd70dfe6b6baa899590c729d6
    message_count: 95
  - topic_metadata:
      name: /mtaps/markers
      type: visualization_msgs/msg/MarkerArray
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 1\n  reliability: reliable\n\
        \  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness:\
        \ automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf
    message_count: 2
  - topic_metadata:
      name: /mtaps/env/control
      type: mtaps_interfaces/msg/PaceControl
      serialization_format: cdr
      offered_qos_profiles: "- history: keep_last\n  depth: 100\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n\
        \  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_908e8d9aed3efedd8d42fc310afb77cfeb8e1f90ba3b9d975a234da40fcfa372
    message_count: 0
  - topic_metadata:
      name: /mtaps/parameter_changes
      type: rcl_interfaces/msg/ParameterEvent
      serialization_format: cdr
      offered_qos_profiles: "- history: unknown\n  depth: 0\n  reliability: reliable\n\
        \  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness:\
        \ automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec:\
        \ 854775807\n  avoid_ros_namespace_conventions: false"
      type_description_hash: RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
    message_count: 0
  - topic_metadata:
      name: /mtaps/teachers/biased_right/alive
      type: std_msgs/msg/Empty
      serialization_format: cdr
      offered_qos_profiles: "- history: unknown\n  depth: 0\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: manual_by_topic\n\
        \  liveliness_lease_duration:\n    sec: 2\n    nsec: 0\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312
    message_count: 0
  - topic_metadata:
      name: /mtaps/env/alive
      type: std_msgs/msg/Empty
      serialization_format: cdr
      offered_qos_profiles: "- history: unknown\n  depth: 0\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: manual_by_topic\n\
        \  liveliness_lease_duration:\n    sec: 2\n    nsec: 0\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312
    message_count: 0
  - topic_metadata:
      name: /mtaps/teachers/biased_left/alive
      type: std_msgs/msg/Empty
      serialization_format: cdr
      offered_qos_profiles: "- history: unknown\n  depth: 0\n  reliability: reliable\n\
        \  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n\
        \  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: manual_by_topic\n\
        \  liveliness_lease_duration:\n    sec: 2\n    nsec: 0\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312
    message_count: 0
  compression_format: ''
  compression_mode: ''
  files:
  - path: sample_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797344551977314836
    duration:
      nanoseconds: 1089349161
    message_count: 407
  custom_data: null
  ros_distro: jazzy
