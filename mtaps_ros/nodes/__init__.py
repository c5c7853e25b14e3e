"""The rclpy shell around mtaps_ros.core.

Importing this package makes every mtaps process announce its DDS participant every 0.25 s instead of
every 3 s (an explicit FASTRTPS_DEFAULT_PROFILES_FILE wins). A participant discovers one started after it
only at its next announcement: measured here under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, 0.04 to 2.7 s
with the default period, at most 0.4 s with this one. Start-up gating (the learner's wait_for_subscribers,
the session's discovery check) still decides when the first step may go out; this makes the wait short.
The variable must be set before rclpy creates the participant, hence at import."""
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


if "FASTRTPS_DEFAULT_PROFILES_FILE" not in os.environ:
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = announcement_profile_file()
