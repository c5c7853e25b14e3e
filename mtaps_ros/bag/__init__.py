"""MCAP bags in the rosbag2 layout, read and written without rclpy; scoring, replay, recovery, fitting."""
