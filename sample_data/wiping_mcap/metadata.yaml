rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 5995000000
  files:
  - duration:
      nanoseconds: 5995000000
    message_count: 2400
    path: wiping_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600001000000
  message_count: 2400
  relative_file_paths:
  - wiping_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767225600001000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1200
    topic_metadata:
      name: /ee_pose
      offered_qos_profiles: ''
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1200
    topic_metadata:
      name: /imu
      offered_qos_profiles: ''
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 8
