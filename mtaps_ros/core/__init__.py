"""The ROS-free core: grid worlds, Policy Shaping, DM-TAPS, teacher models and the headless runner."""
