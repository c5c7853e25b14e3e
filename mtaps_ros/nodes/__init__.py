"""The rclpy shell: each node translates messages and parameters into calls on mtaps_ros.core."""
