"""BagReader: reads a bag directory (NAME/ with metadata.yaml and NAME_0.mcap) or a bare .mcap with `mcap`
and `mcap-ros2-support`, no rclpy. Messages come in file order (= receive order for our writers) from one
sequential pass, which also works on a file whose writer died: reading stops at the first incomplete
record and `cut` says where, so every whole message before it is still delivered."""
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from mtaps_ros.bag.writer import TopicRecord

MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagReadError(Exception):
    """A path that is not a readable bag; the message names the path and the problem."""


class BagMessage(NamedTuple):
    topic: str
    log_time_ns: int
    message: Any          # a decoded message (attributes named as the fields), or CDR bytes with raw=True


@dataclass
class Cut:
    """Where a file without a proper end stops being readable."""
    offset: int           # end of the last whole record
    file_size: int
    reason: str

    @property
    def lost_bytes(self):
        return self.file_size - self.offset


def resolve_mcap(path):
    """The .mcap file of a bag: a directory's file named by metadata.yaml (else its only .mcap), or the
    path itself when it is a file."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagReadError(f"{path}: no such bag (neither a directory nor an .mcap file)")
    metadata_path = path / "metadata.yaml"
    if metadata_path.is_file():
        try:
            # libyaml's loader when PyYAML has it: the pure-Python one took a fifth of scoring many small bags
            metadata = yaml.load(metadata_path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            names = metadata["rosbag2_bagfile_information"]["relative_file_paths"]
        except (yaml.YAMLError, KeyError, TypeError) as error:
            raise BagReadError(f"{metadata_path}: not rosbag2 metadata ({error!r})") from None
        if len(names) != 1:
            raise BagReadError(f"{metadata_path}: relative_file_paths lists {len(names)} files; "
                               f"only single-file bags are supported")
        return path / Path(names[0]).name
    found = sorted(path.glob("*.mcap"))
    if len(found) != 1:
        raise BagReadError(f"{path}: expected one .mcap file (or a metadata.yaml naming it), found {len(found)}")
    return found[0]


def topic_record(channel, schema):
    return TopicRecord(channel.topic, schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""),
                       channel.metadata.get("topic_type_hash", ""))


class BagReader:
    """One bag. Iterate `messages()`; `topics()` gives each channel's TopicRecord with its message count.
    `decoder_factory` is an mcap DecoderFactory (default: mcap_ros2's)."""

    def __init__(self, path, decoder_factory=None):
        self.path = Path(path)
        self.mcap_path = resolve_mcap(self.path)
        self.cut = None               # set by a pass that met an incomplete file
        self.metadata_records = []    # (name, dict) of every Metadata record met by the last pass
        self._decoders = decoder_factory or DecoderFactory()
        with open(self.mcap_path, "rb") as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagReadError(f"{self.mcap_path}: not an MCAP file (bad magic)")

    def is_complete(self):
        """Whether the file ends with a summary and footer, i.e. its writer closed it."""
        with open(self.mcap_path, "rb") as stream:
            try:
                stream.seek(-len(MCAP_MAGIC), 2)
            except OSError:
                return False
            if stream.read() != MCAP_MAGIC:
                return False
            stream.seek(0)
            try:
                return SeekingReader(stream).get_summary() is not None
            except (McapError, ValueError, OSError):
                return False

    def records(self):
        """Every whole record in file order; on an incomplete file, stops at the cut and sets `cut`."""
        self.cut = None
        self.metadata_records = []
        with open(self.mcap_path, "rb") as stream:
            offset = 0
            try:
                for record in StreamReader(stream, record_size_limit=1 << 30).records:
                    offset = stream.tell()
                    if isinstance(record, Metadata):
                        self.metadata_records.append((record.name, dict(record.metadata)))
                    yield record
                    if isinstance(record, Footer):
                        return
            except (McapError, ValueError, EOFError) as error:   # struct.error is a ValueError
                self.cut = Cut(offset, self.mcap_path.stat().st_size, f"{type(error).__name__}: {error}")

    def messages(self, topics=None, raw=False):
        """BagMessage(topic, log_time_ns, message) for every message (of `topics`, when given)."""
        wanted = set(topics) if topics is not None else None
        schemas, channels, decoders = {}, {}, {}
        for record in self.records():
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    raise BagReadError(f"{self.mcap_path}: message on unknown channel {record.channel_id}")
                if wanted is not None and channel.topic not in wanted:
                    continue
                if raw:
                    yield BagMessage(channel.topic, record.log_time, record.data)
                    continue
                decode = decoders.get(record.channel_id)
                if decode is None:
                    decode = decoders[record.channel_id] = self._decoder(channel, schemas)
                yield BagMessage(channel.topic, record.log_time, decode(record.data))
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record

    def _decoder(self, channel, schemas):
        decode = self._decoders.decoder_for(channel.message_encoding, schemas.get(channel.schema_id))
        if decode is None:
            raise BagReadError(f"{self.mcap_path}: cannot decode {channel.topic} "
                               f"(encoding {channel.message_encoding!r}, schema id {channel.schema_id})")
        return decode

    def topics(self):
        """topic -> TopicRecord (type, offered_qos_profiles, type hash, message count), from the summary of
        a complete file, else from a full pass."""
        if self.is_complete():
            with open(self.mcap_path, "rb") as stream:
                summary = SeekingReader(stream).get_summary()
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            result = {}
            for channel_id, channel in summary.channels.items():
                record = topic_record(channel, summary.schemas.get(channel.schema_id))
                record.message_count = counts.get(channel_id, 0)
                result[channel.topic] = record
            return result
        return scan_topics(self.records())


def scan_topics(records):
    """topic -> TopicRecord with counts, from an iterable of MCAP records."""
    schemas, by_channel = {}, {}
    for record in records:
        if isinstance(record, Message):
            by_channel[record.channel_id].message_count += 1
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            by_channel[record.id] = topic_record(record, schemas.get(record.schema_id))
    return {record.topic: record for record in by_channel.values()}


def read_messages(path, topics=None, raw=False):
    """Shorthand: BagReader(path).messages(topics, raw)."""
    return BagReader(path).messages(topics, raw)
