"""BagReader: reads a bag directory (NAME/ with metadata.yaml and NAME_0.mcap) or a bare .mcap, no rclpy.
Messages come in file order (log-time order for our writers) from one sequential pass over the file's bytes
(bag/mcapfile.py), chunked or not, compressed or not. The pass also works on a file whose writer died:
reading stops at the first incomplete record, keeps the whole messages of a chunk cut there, and `cut`
says where, so every whole message before it is still delivered."""
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.opcode import Opcode
from mcap.records import Channel, Message, Schema
from mcap_ros2.decoder import DecoderFactory

from mtaps_ros.bag import mcapfile
from mtaps_ros.bag.writer import TopicRecord

MCAP_MAGIC = mcapfile.MAGIC
_CHANNEL_ID = struct.Struct("<H")
_LOG_TIME = struct.Struct("<Q")
_DATA_AT = mcapfile.MESSAGE_HEAD.size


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


@dataclass
class SalvagedChunk:
    """A chunk cut by the end of the file, whose whole records were still read."""
    compression: str      # "" (none), "zstd" or "lz4"
    cut_bytes: int        # from the chunk's start to the end of the file
    messages: int         # whole messages read from it
    tail_head: bytes      # the first bytes of its incomplete record, if any


def yaml_problem(error):
    """A YAML error in one line: its problem and where, not the repr of libyaml's Mark objects."""
    mark = getattr(error, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{getattr(error, 'problem', None) or type(error).__name__}{where}"


def resolve_mcap(path):
    """The .mcap file of a bag: a directory's file named by metadata.yaml (else its only .mcap), or the
    path itself when it is a file."""
    path = Path(path)
    try:
        return _resolve_mcap(path)
    except OSError as error:     # a name too long, a directory that cannot be listed
        raise BagReadError(f"{path}: {error.strerror or error}") from None


def _resolve_mcap(path):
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
        except yaml.YAMLError as error:
            raise BagReadError(f"{metadata_path}: not YAML ({yaml_problem(error)})") from None
        except (KeyError, TypeError, UnicodeDecodeError):
            raise BagReadError(f"{metadata_path}: not rosbag2 metadata (no "
                               f"rosbag2_bagfile_information.relative_file_paths list)") from None
        if not isinstance(names, list) or len(names) != 1:
            raise BagReadError(f"{metadata_path}: relative_file_paths must list exactly one file; "
                               f"only single-file bags are supported")
        return path / Path(str(names[0])).name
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
        self.salvaged_chunk = None    # SalvagedChunk: a chunk cut at the end, when the last pass met one
        self.chunk_compressions = []  # the compression of every chunk met by the last pass
        self._decoders = decoder_factory or DecoderFactory()
        try:
            with open(self.mcap_path, "rb") as stream:
                magic = stream.read(len(MCAP_MAGIC))
        except OSError as error:
            raise BagReadError(f"{self.mcap_path}: cannot read ({error.strerror or error})") from None
        if magic != MCAP_MAGIC:
            raise BagReadError(f"{self.mcap_path}: not an MCAP file (bad magic)")

    def read_bytes(self):
        """The whole file (bags are read in one piece: it is the fastest way, and they fit in memory)."""
        try:
            return self.mcap_path.read_bytes()
        except OSError as error:
            raise BagReadError(f"{self.mcap_path}: cannot read ({error.strerror})") from None

    def is_complete(self):
        """Whether the file ends with a summary and footer, i.e. its writer closed it."""
        try:
            return self.summary() is not None
        except BagReadError:
            return False

    def summary(self):
        """The summary section of a complete file as `Summary`, else None (no footer: the writer died)."""
        return read_summary(self.read_bytes(), self.mcap_path)

    def spans(self):
        """(buffer, start, end): runs of whole records in file order, each a top-level record alone or the
        records of a chunk (buffer is then its decompressed records), framing already checked. Stops at the
        data end, or at a cut, which sets `cut` after the whole records of a chunk cut there."""
        self.cut = None
        self.metadata_records = []
        self.salvaged_chunk = None
        self.chunk_compressions = []
        data = self.read_bytes()
        at = len(MCAP_MAGIC)
        try:
            for record in mcapfile.records(data, at):
                at = record.start
                if record.opcode == Opcode.CHUNK:
                    head = mcapfile.chunk_head(data, record.body, record.end)
                    self.chunk_compressions.append(head.compression)
                    inner = mcapfile.decompress(head.compression, data[head.records_at:record.end],
                                                head.uncompressed_size)
                    if mcapfile.whole_records_end(inner, 0, len(inner)) != len(inner):
                        raise ValueError(f"chunk at byte {record.start} holds a broken record")
                    yield inner, 0, len(inner)
                    continue
                if record.opcode in (Opcode.DATA_END, Opcode.FOOTER):
                    return
                if record.opcode == Opcode.METADATA:
                    metadata = mcapfile.parse(data, record)
                    self.metadata_records.append((metadata.name, dict(metadata.metadata)))
                yield data, record.start, record.end
            self.cut = Cut(len(data), len(data), "no data end record: the writer did not close the file")
        except mcapfile.Truncated as error:
            yield from self._salvage_chunk(data, error.offset)
            self.cut = Cut(error.offset, len(data), error.reason)
        except ValueError as error:
            self.cut = Cut(at, len(data), str(error))

    def _salvage_chunk(self, data, offset):
        """The whole records of a Chunk cut at the end of the file, as `mcap recover` keeps them (from a
        compressed one, as much as its surviving bytes decompress to); sets `salvaged_chunk`."""
        if data[offset:offset + 1] != bytes([Opcode.CHUNK]):
            return
        try:
            head = mcapfile.chunk_head(data, offset + mcapfile.RECORD_HEAD.size, len(data))
        except ValueError:
            return
        self.chunk_compressions.append(head.compression)
        inner = mcapfile.decompress_prefix(head.compression, data[head.records_at:])
        end = mcapfile.whole_records_end(inner, 0, len(inner))
        messages = sum(record.opcode == Opcode.MESSAGE for record in mcapfile.records(inner, 0, end))
        self.salvaged_chunk = SalvagedChunk(head.compression, len(data) - offset, messages,
                                            inner[end:end + mcapfile.RECORD_HEAD.size + 2])
        yield inner, 0, end

    def walk(self):
        """(buffer, RawRecord) of every whole record in file order, those inside chunks included; see spans."""
        for buffer, start, end in self.spans():
            for record in mcapfile.records(buffer, start, end):
                yield buffer, record

    def records(self):
        """Every whole Schema, Channel, Metadata and Message record in file order, as `mcap.records` objects
        (what `mtaps recover` copies); on an incomplete file, stops at the cut and sets `cut`."""
        for buffer, record in self.walk():
            if record.opcode == Opcode.MESSAGE:
                channel_id, sequence, log_time, publish_time = mcapfile.message_head(buffer, record)
                yield Message(channel_id=channel_id, sequence=sequence, log_time=log_time, publish_time=publish_time,
                              data=bytes(buffer[record.body + _DATA_AT:record.end]))
            elif record.opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA):
                yield mcapfile.parse(buffer, record)

    def messages(self, topics=None, raw=False):
        """BagMessage(topic, log_time_ns, message) for every message (of `topics`, when given). A message of
        a topic not wanted is skipped by its channel id alone, unparsed. The hot loop of scoring: records are
        framed inline here rather than through mcapfile.records."""
        wanted = set(topics) if topics is not None else None
        schemas, channels, decoders = {}, {}, {}
        chosen = {}          # channel id -> topic, of the wanted channels
        head_of, channel_id_of, log_time_of = mcapfile.RECORD_HEAD.unpack_from, _CHANNEL_ID.unpack_from, \
            _LOG_TIME.unpack_from
        head_size, message_opcode = mcapfile.RECORD_HEAD.size, Opcode.MESSAGE
        for buffer, offset, end in self.spans():
            while offset < end:
                opcode, length = head_of(buffer, offset)
                body = offset + head_size
                offset = body + length
                if opcode == message_opcode:
                    channel_id, = channel_id_of(buffer, body)
                    topic = chosen.get(channel_id)
                    if topic is None:
                        if channel_id not in channels:
                            raise BagReadError(f"{self.mcap_path}: message on unknown channel {channel_id}")
                        continue
                    log_time, = log_time_of(buffer, body + 6)
                    data = buffer[body + _DATA_AT:offset]
                    if raw:
                        yield BagMessage(topic, log_time, data)
                        continue
                    decode = decoders.get(channel_id)
                    if decode is None:
                        decode = decoders[channel_id] = self._decoder(channels[channel_id], schemas)
                    yield BagMessage(topic, log_time, decode(data))
                elif opcode == Opcode.SCHEMA:
                    schema = mcapfile.parse(buffer, mcapfile.RawRecord(opcode, body - head_size, body, offset))
                    schemas[schema.id] = schema
                elif opcode == Opcode.CHANNEL:
                    channel = mcapfile.parse(buffer, mcapfile.RawRecord(opcode, body - head_size, body, offset))
                    channels[channel.id] = channel
                    if wanted is None or channel.topic in wanted:
                        chosen[channel.id] = channel.topic

    def _decoder(self, channel, schemas):
        decode = self._decoders.decoder_for(channel.message_encoding, schemas.get(channel.schema_id))
        if decode is None:
            raise BagReadError(f"{self.mcap_path}: cannot decode {channel.topic} "
                               f"(encoding {channel.message_encoding!r}, schema id {channel.schema_id})")
        return decode

    def topics(self):
        """topic -> TopicRecord (type, offered_qos_profiles, type hash, message count), from the summary of
        a complete file, else from a full pass."""
        summary = self.summary()
        if summary is None or summary.statistics is None:
            return scan_topics(self.records())
        counts = summary.statistics.channel_message_counts
        result = {}
        for channel in summary.channels.values():
            record = topic_record(channel, summary.schemas.get(channel.schema_id))
            record.message_count = counts.get(channel.id, 0)
            result[channel.topic] = record
        return result


@dataclass
class Summary:
    """The summary section of a complete file, parsed."""
    footer: Any
    schemas: dict
    channels: dict
    statistics: Any
    chunk_indexes: list
    metadata_indexes: list
    summary_offsets: list
    other: list          # any other record found there (opcode, start)


def read_summary(data, path):
    """Summary of a file whose footer is intact, else None; a footer pointing at garbage is a BagReadError."""
    try:
        footer = mcapfile.read_footer(data)
    except ValueError:
        return None
    if footer is None:
        return None
    end = len(data) - len(MCAP_MAGIC) - mcapfile.FOOTER_SIZE
    summary = Summary(footer, {}, {}, None, [], [], [], [])
    if footer.summary_start == 0:
        return summary
    if not len(MCAP_MAGIC) <= footer.summary_start <= end:
        raise BagReadError(f"{path}: the footer's summary start {footer.summary_start} is outside the file")
    try:
        for record in mcapfile.records(data, footer.summary_start, end):
            if record.opcode not in mcapfile.PARSERS or record.opcode == Opcode.CHUNK:
                summary.other.append((record.opcode, record.start))
                continue
            parsed = mcapfile.parse(data, record)
            if isinstance(parsed, Schema):
                summary.schemas[parsed.id] = parsed
            elif isinstance(parsed, Channel):
                summary.channels[parsed.id] = parsed
            elif record.opcode == Opcode.STATISTICS:
                summary.statistics = parsed
            elif record.opcode == Opcode.CHUNK_INDEX:
                summary.chunk_indexes.append(parsed)
            elif record.opcode == Opcode.METADATA_INDEX:
                summary.metadata_indexes.append(parsed)
            elif record.opcode == Opcode.SUMMARY_OFFSET:
                summary.summary_offsets.append(parsed)
            else:
                summary.other.append((record.opcode, record.start))
    except (mcapfile.Truncated, ValueError) as error:
        raise BagReadError(f"{path}: broken summary section ({error})") from None
    return summary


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
