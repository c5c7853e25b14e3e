"""The rclpy shell around mtaps_ros.core.

Importing this package makes every mtaps process use Fast DDS over UDP (loopback) only. Measured here: with
the default shared-memory transport, a subscriber started before its publishers' processes received nothing
from some of them (e.g. no /mtaps/transition at all, while the learner did get them); over UDPv4 every
message arrived. The variable must be set before rclpy creates the participant; an explicit setting wins."""
import os

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
