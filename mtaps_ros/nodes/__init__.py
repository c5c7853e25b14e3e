"""The rclpy shell around mtaps_ros.core. Importing it changes nothing in the process: each entry point applies
the mtaps Fast DDS profile itself (dds_profile.apply) before rclpy.init."""
