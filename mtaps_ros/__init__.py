"""mtaps_ros: DM-TAPS multi-teacher interactive RL, a ROS-free core with a thin ROS 2 shell."""
