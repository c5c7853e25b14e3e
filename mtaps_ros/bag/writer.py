"""BagWriter: a bag in the rosbag2 (Jazzy) MCAP layout, written as rosbag2's MCAP storage writes it.

NAME/NAME_0.mcap + NAME/metadata.yaml; profile `ros2`; one `ros2msg` schema per type (schema.msgdef_text);
`cdr` channels carrying `offered_qos_profiles` and `topic_type_hash`; a `rosbag2` metadata record at open
and at close. Messages go into chunks (uncompressed, zstd or lz4), each followed by its message indexes,
and the summary holds the schemas, channels, statistics, chunk and metadata indexes and summary offsets:
what indexed readers (rosbags, Foxglove, `mcap cat`) need.

Crash safety: a chunk is closed and handed to the operating system at every flush, so a kill -9 loses only
the messages written since the last flush. Within a chunk, messages are sorted by log time, and a flush can
hold back the newest ones (`flush(before_ns=...)`): the recorder's reorder window (docs/DESIGN.md, Bags)."""
import operator
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, MessageIndex, Metadata, MetadataIndex,
                          Schema, Statistics, SummaryOffset)
from mcap.well_known import MessageEncoding, SchemaEncoding

from mtaps_ros.bag import mcapfile, qos, schema

BAG_VERSION = 9
ROS_DISTRO = "jazzy"
METADATA_RECORD = "rosbag2"
LIBRARY = "mtaps_ros BagWriter"
COMPRESSIONS = {"none": "", "zstd": "zstd", "lz4": "lz4"}
# rosbag2's MCAP storage closes a chunk at 768 KiB of records (the mcap C++ writer's default)
CHUNK_SIZE = 768 * 1024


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
    schema's own encoder (the headless runner). Topics must be added before their first message.

    A chunk is closed when its records reach `chunk_size` bytes, on `flush()`, and on a write at least
    `flush_interval_s` after the last flush (None: only on flush(), as the recorder drives it)."""

    def __init__(self, bag_dir, flush_interval_s=0.5, compression="none", chunk_size=CHUNK_SIZE,
                 clock=time.monotonic):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, not {compression!r}")
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagExistsError(f"{self.bag_dir} already exists: choose another output name "
                                 f"or remove the old bag first")
        self.bag_dir.mkdir(parents=True)
        self.mcap_path = self.bag_dir / mcap_name(self.bag_dir)
        self._stream = open(self.mcap_path, "xb")
        self._offset = 0
        self._compression = COMPRESSIONS[compression]
        self._chunk_size = chunk_size
        self._schemas = {}            # type name -> Schema record
        self._channels = {}           # topic -> (Channel record, TopicRecord)
        self._pending = []            # (log time, channel id, sequence, publish time, data) of the open chunk
        self._pending_bytes = 0
        self._chunk_indexes = []
        self._metadata_indexes = []
        self.start_ns = None          # log times of the first and last message
        self.end_ns = 0
        self.out_of_order = 0         # messages older than one already in an earlier chunk
        self._clock = clock
        self._flush_interval_s = flush_interval_s
        self._last_flush = clock()
        self.closed = False
        self._append(mcapfile.MAGIC + mcapfile.serialize(Header(profile="ros2", library=LIBRARY)))
        self._add_metadata(METADATA_RECORD, metadata_record(self._metadata()))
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
        """Register a channel exactly as another bag recorded it (schema text, QoS text, hash): `mtaps recover`.
        Schema and Channel records go into the file at once, outside chunks: a crash never loses a topic."""
        if record.topic in self._channels:
            raise ValueError(f"{self.bag_dir}: topic {record.topic} is already registered")
        new = []
        if record.type_name not in self._schemas:
            new.append(Schema(id=len(self._schemas) + 1, name=record.type_name, encoding=SchemaEncoding.ROS2,
                              data=msgdef.encode()))
            self._schemas[record.type_name] = new[-1]
        channel = Channel(id=len(self._channels) + 1, topic=record.topic, message_encoding=MessageEncoding.CDR,
                          schema_id=self._schemas[record.type_name].id,
                          metadata={"offered_qos_profiles": record.offered_qos_profiles,
                                    "topic_type_hash": record.type_hash})
        self._channels[record.topic] = (channel, TopicRecord(record.topic, record.type_name,
                                                             record.offered_qos_profiles, record.type_hash))
        self._append(mcapfile.serialize(*new, channel))

    def write(self, topic, cdr, log_time_ns, publish_time_ns=None):
        """Append one serialized message to the open chunk. log_time_ns is the receive time (> 0: readers
        such as rosbags treat a zero start time as 'no messages')."""
        if log_time_ns <= 0:
            raise ValueError(f"{self.bag_dir}: log time must be > 0 ns, got {log_time_ns}")
        channel, record = self._channels[topic]
        data = bytes(cdr)
        self._pending.append((log_time_ns, channel.id, record.message_count,
                              log_time_ns if publish_time_ns is None else publish_time_ns, data))
        self._pending_bytes += mcapfile.MESSAGE_RECORD_HEAD.size + len(data)
        record.message_count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        if self._flush_interval_s is not None and self._clock() - self._last_flush >= self._flush_interval_s:
            self.flush()
        elif self._pending_bytes >= self._chunk_size:
            self._write_chunk()

    def write_message(self, topic, message, log_time_ns):
        """Encode a message dict (field name -> value, nested dicts, lists) as CDR and append it."""
        self.write(topic, schema.encoder(self._channels[topic][1].type_name)(message), log_time_ns)

    def flush(self):
        """Close the open chunk and hand everything so far to the operating system: a kill -9 after this
        loses none of it."""
        self._write_chunk()
        self._stream.flush()
        self._last_flush = self._clock()

    def _append(self, data):
        self._stream.write(data)
        self._offset += len(data)

    def _add_metadata(self, name, data):
        record = mcapfile.serialize(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=self._offset, length=len(record), name=name))
        self._append(record)

    def _write_chunk(self):
        """The open chunk, its messages in log-time order (stable), then one MessageIndex per channel."""
        if not self._pending:
            return
        pending, self._pending, self._pending_bytes = self._pending, [], 0
        pending.sort(key=operator.itemgetter(0))
        if self._chunk_indexes and pending[0][0] < self._chunk_indexes[-1].message_end_time:
            last_end = self._chunk_indexes[-1].message_end_time
            self.out_of_order += sum(1 for message in pending if message[0] < last_end)
        parts, index, offset = [], {}, 0
        for log_time, channel_id, sequence, publish_time, data in pending:
            part = mcapfile.message_record(channel_id, sequence, log_time, publish_time, data)
            index.setdefault(channel_id, []).append((log_time, offset))
            parts.append(part)
            offset += len(part)
        records = b"".join(parts)
        payload = mcapfile.compress(self._compression, records)
        chunk = mcapfile.serialize(Chunk(compression=self._compression, data=payload,
                                         message_start_time=pending[0][0], message_end_time=pending[-1][0],
                                         uncompressed_crc=zlib.crc32(records), uncompressed_size=len(records)))
        chunk_start = self._offset
        position = chunk_start + len(chunk)
        index_offsets, index_parts = {}, []
        for channel_id in sorted(index):
            index_parts.append(mcapfile.serialize(MessageIndex(channel_id=channel_id, records=index[channel_id])))
            index_offsets[channel_id] = position
            position += len(index_parts[-1])
        self._append(chunk + b"".join(index_parts))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=pending[0][0], message_end_time=pending[-1][0], chunk_start_offset=chunk_start,
            chunk_length=len(chunk), message_index_offsets=index_offsets,
            message_index_length=position - chunk_start - len(chunk), compression=self._compression,
            compressed_size=len(payload), uncompressed_size=len(records)))

    def _metadata(self):
        return bag_metadata(self.mcap_path.name, list(self.topics.values()), self.start_ns or 0, self.end_ns)

    def _summary(self):
        """Summary section (schemas, channels, statistics, chunk and metadata indexes, their offsets) + Footer."""
        channels = [channel for channel, _ in self._channels.values()]
        statistics = Statistics(
            message_count=sum(record.message_count for _, record in self._channels.values()),
            schema_count=len(self._schemas), channel_count=len(channels), attachment_count=0,
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self.start_ns or 0, message_end_time=self.end_ns,
            channel_message_counts={channel.id: record.message_count for channel, record in self._channels.values()
                                    if record.message_count})
        groups = [(Opcode.SCHEMA, list(self._schemas.values())), (Opcode.CHANNEL, channels),
                  (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                  (Opcode.METADATA_INDEX, self._metadata_indexes)]
        summary_start = self._offset
        parts, offsets, position = [], [], summary_start
        for opcode, group in groups:
            if group:
                parts.append(mcapfile.serialize(*group))
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=position, group_length=len(parts[-1])))
                position += len(parts[-1])
        parts.append(mcapfile.serialize(*offsets))
        summary = b"".join(parts)
        footer = Footer(summary_start=summary_start, summary_offset_start=position,
                        summary_crc=mcapfile.footer_crc(summary, summary_start, position))
        return summary + mcapfile.serialize(footer) + mcapfile.MAGIC

    def close(self):
        """Write the last chunk, the closing `rosbag2` record and the summary, then metadata.yaml. Safe to call
        twice."""
        if self.closed:
            return
        self.closed = True
        self._write_chunk()
        metadata = self._metadata()
        self._add_metadata(METADATA_RECORD, metadata_record(metadata))
        self._append(mcapfile.serialize(DataEnd(data_section_crc=0)))
        self._append(self._summary())
        self._stream.close()
        write_metadata_yaml(self.bag_dir, metadata)

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
