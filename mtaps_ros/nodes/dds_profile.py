"""The Fast DDS profile of every mtaps process: it announces the DDS participant every 0.25 s instead of
every 3 s, and its reliable writers repair a lost sample within about 0.1 s instead of 3 s. A participant
discovers one started after it only at its next announcement: measured here under
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, 0.04 to 2.7 s with the default period, at most 0.4 s with this one.
Start-up gating (the learner's wait_for_subscribers, the session's discovery check) still decides when the first
step may go out; this makes the wait short.

Fast DDS reads FASTRTPS_DEFAULT_PROFILES_FILE when rclpy.init creates the process's participant, so every entry
point that calls rclpy.init calls `apply()` just before it; importing a node module changes nothing."""
import hashlib
import os
import tempfile
from pathlib import Path

# Reliable writers send a HEARTBEAT this often while a reader has not acknowledged everything: a sample lost on
# the way is asked for and sent again within about this period plus a round trip. Fast DDS's default is 3 s,
# which across a link with 2 % loss left a lockstep env stepping without a teacher's feedback (its 2 s
# feedback_timeout ran out first, 1-7 steps a run) in 10 of 10 demo runs. A heartbeat is a few dozen bytes,
# sent while a sample is unacknowledged.
RELIABLE_HEARTBEAT_PERIOD_S = 0.1

ANNOUNCEMENT_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="mtaps_participant" is_default_profile="true">
      <rtps><builtin><discovery_config>
        <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
      </discovery_config></builtin></rtps>
    </participant>
    <data_writer profile_name="mtaps_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>{heartbeat_ns}</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
""".replace("{heartbeat_ns}", str(round(RELIABLE_HEARTBEAT_PERIOD_S * 1e9)))


def announcement_profile_file():
    """The profile above as a file (Fast DDS reads profiles from a path), written once per user."""
    digest = hashlib.sha256(ANNOUNCEMENT_PROFILE.encode()).hexdigest()[:12]   # another checkout's profile differs
    path = Path(tempfile.gettempdir()) / f"mtaps-fastdds-{os.getuid()}-{digest}.xml"
    if not path.exists() or path.read_text() != ANNOUNCEMENT_PROFILE:
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(ANNOUNCEMENT_PROFILE)
        partial.replace(path)
    return str(path)


def apply() -> None:
    """Point this process's Fast DDS at the profile above, before rclpy.init: an explicit call made once by each
    entry point, not an import side effect, so that importing mtaps_ros.nodes leaves os.environ alone. A
    FASTRTPS_DEFAULT_PROFILES_FILE already set (by the user, or inherited from an mtaps parent) wins."""
    if "FASTRTPS_DEFAULT_PROFILES_FILE" not in os.environ:
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = announcement_profile_file()
