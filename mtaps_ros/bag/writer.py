"""BagWriter: a bag in the rosbag2 (Jazzy) MCAP layout, written with the `mcap` library's Writer.

NAME/NAME_0.mcap + NAME/metadata.yaml; profile `ros2`; one `ros2msg` schema per type (schema.msgdef_text);
`cdr` channels carrying `offered_qos_profiles` and `topic_type_hash`; a `rosbag2` metadata record at open
and at close. Messages are written unchunked and the file is flushed at least every `flush_interval_s`:
the mcap Writer can only close a chunk when it is full, and an open chunk is exactly what a killed writer
loses, so without chunks a crash loses at most the last flush interval (`mtaps recover` repairs the rest)."""
import time
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from mtaps_ros.bag import qos, schema

BAG_VERSION = 9
ROS_DISTRO = "jazzy"
METADATA_RECORD = "rosbag2"
LIBRARY = "mtaps_ros BagWriter (mcap Writer)"


class BagExistsError(FileExistsError):
    """The output bag already exists: a recording is never overwritten."""


@dataclass
class TopicRecord:
    """One channel as metadata.yaml describes it."""
    topic: str
    type_name: str
    offered_qos_profiles: str
    type_hash: str
    message_count: int = 0


def bag_metadata(mcap_name, topics, start_ns, end_ns):
    """The rosbag2 BagMetadata mapping (version 9) for one file: what metadata.yaml holds under
    `rosbag2_bagfile_information` and the `rosbag2` record's serialized_metadata holds bare."""
    count = sum(t.message_count for t in topics)
    start_ns, duration_ns = (start_ns, end_ns - start_ns) if count else (0, 0)

    def span():   # a fresh dict each time: shared ones would be dumped as YAML anchors
        return {"starting_time": {"nanoseconds_since_epoch": start_ns}, "duration": {"nanoseconds": duration_ns}}
    return {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap_name],
        **span(),
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.topic, "type": t.type_name, "serialization_format": "cdr",
                                "offered_qos_profiles": t.offered_qos_profiles,
                                "type_description_hash": t.type_hash},
             "message_count": t.message_count}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": mcap_name, **span(), "message_count": count}],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


def dump_yaml(data):
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


def metadata_record(metadata):
    """The key/values of the `rosbag2` MCAP metadata record."""
    return {"ROS_DISTRO": ROS_DISTRO, "serialized_metadata": dump_yaml(metadata)}


def write_metadata_yaml(bag_dir, metadata):
    path = Path(bag_dir) / "metadata.yaml"
    path.write_text(dump_yaml({"rosbag2_bagfile_information": metadata}))
    return path


def mcap_name(bag_dir):
    """rosbag2's file naming: bags/NAME -> NAME_0.mcap."""
    return f"{Path(bag_dir).name}_0.mcap"


class BagWriter:
    """Writes one bag. `write` takes CDR bytes as DDS delivered them; `write_message` encodes a dict with the
    schema's own encoder (the headless runner). Topics must be added before their first message."""

    def __init__(self, bag_dir, flush_interval_s=0.5, clock=time.monotonic):
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagExistsError(f"{self.bag_dir} already exists: choose another output name "
                                 f"or remove the old bag first")
        self.bag_dir.mkdir(parents=True)
        self.mcap_path = self.bag_dir / mcap_name(self.bag_dir)
        self._stream = open(self.mcap_path, "xb")
        self._writer = Writer(self._stream, compression=CompressionType.NONE, use_chunking=False)
        self._writer.start(profile="ros2", library=LIBRARY)
        self._schema_ids = {}
        self._channels = {}      # topic -> (channel id, TopicRecord)
        self.start_ns = None     # log times of the first and last message
        self.end_ns = 0
        self._clock = clock
        self._flush_interval_s = flush_interval_s
        self._last_flush = clock()
        self.closed = False
        self._writer.add_metadata(METADATA_RECORD, metadata_record(self._metadata()))
        self.flush()

    @property
    def topics(self):
        """topic -> TopicRecord, with the message counts so far."""
        return {topic: record for topic, (_, record) in self._channels.items()}

    def add_topic(self, topic, type_name, qos_profiles=()):
        """Register a channel (and its type's schema, once). Adding a topic again with the same type is a
        no-op, so a recorder can call this on every graph poll; another type is refused."""
        type_name = schema.full_type(type_name)
        if topic in self._channels:
            known = self._channels[topic][1].type_name
            if known != type_name:
                raise ValueError(f"{self.bag_dir}: topic {topic} is recorded as {known}, not {type_name}")
            return
        self.copy_channel(TopicRecord(topic, type_name, qos.dump_profiles(qos_profiles), schema.type_hash(type_name)),
                          schema.msgdef_text(type_name))

    def copy_channel(self, record, msgdef):
        """Register a channel exactly as another bag recorded it (schema text, QoS text, hash): `mtaps recover`."""
        if record.topic in self._channels:
            raise ValueError(f"{self.bag_dir}: topic {record.topic} is already registered")
        if record.type_name not in self._schema_ids:
            self._schema_ids[record.type_name] = self._writer.register_schema(
                record.type_name, SchemaEncoding.ROS2, msgdef.encode())
        channel_id = self._writer.register_channel(
            record.topic, MessageEncoding.CDR, self._schema_ids[record.type_name],
            {"offered_qos_profiles": record.offered_qos_profiles, "topic_type_hash": record.type_hash})
        self._channels[record.topic] = (channel_id, TopicRecord(record.topic, record.type_name,
                                                                record.offered_qos_profiles, record.type_hash))

    def write(self, topic, cdr, log_time_ns, publish_time_ns=None):
        """Append one serialized message. log_time_ns is the receive time (> 0: readers such as rosbags
        treat a zero start time as 'no messages')."""
        if log_time_ns <= 0:
            raise ValueError(f"{self.bag_dir}: log time must be > 0 ns, got {log_time_ns}")
        channel_id, record = self._channels[topic]
        self._writer.add_message(channel_id, log_time_ns, bytes(cdr),
                                 log_time_ns if publish_time_ns is None else publish_time_ns,
                                 record.message_count)
        record.message_count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        if self._clock() - self._last_flush >= self._flush_interval_s:
            self.flush()

    def write_message(self, topic, message, log_time_ns):
        """Encode a message dict (field name -> value, nested dicts, lists) as CDR and append it."""
        self.write(topic, schema.encoder(self._channels[topic][1].type_name)(message), log_time_ns)

    def flush(self):
        """Hand everything written so far to the operating system: a kill -9 after this loses none of it."""
        self._stream.flush()
        self._last_flush = self._clock()

    def _metadata(self):
        return bag_metadata(self.mcap_path.name, list(self.topics.values()), self.start_ns or 0, self.end_ns)

    def close(self):
        """Write the closing `rosbag2` record and the summary, then metadata.yaml. Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        metadata = self._metadata()
        self._writer.add_metadata(METADATA_RECORD, metadata_record(metadata))
        self._writer.finish()
        self._stream.close()
        write_metadata_yaml(self.bag_dir, metadata)

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
