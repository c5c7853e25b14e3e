"""The rclpy shell around mtaps_ros.core.

Importing this package sets up Fast DDS for every mtaps process before rclpy creates its participant
(explicit settings in the environment win). Measured here, with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST:
- the default shared-memory transport lost every message of some publisher-subscriber pairs (a subscriber
  started before the env got no /mtaps/transition at all, while the learner got them); UDPv4 lost none;
- over UDPv4 a participant needed 2.7 s to discover one started after it, because discovery then waits for
  the next participant announcement (every 3 s by default); announcing every 0.25 s brings it to 0.4 s."""
import os
import tempfile
from pathlib import Path

ANNOUNCEMENT_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="mtaps_participant" is_default_profile="true">
      <rtps><builtin><discovery_config>
        <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
      </discovery_config></builtin></rtps>
    </participant>
  </profiles>
</dds>
"""


def announcement_profile_file():
    """The profile above as a file (Fast DDS reads profiles from a path), written once per user."""
    path = Path(tempfile.gettempdir()) / f"mtaps-fastdds-{os.getuid()}.xml"
    if not path.exists() or path.read_text() != ANNOUNCEMENT_PROFILE:
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(ANNOUNCEMENT_PROFILE)
        partial.replace(path)
    return str(path)


os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
if "FASTRTPS_DEFAULT_PROFILES_FILE" not in os.environ:
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = announcement_profile_file()
