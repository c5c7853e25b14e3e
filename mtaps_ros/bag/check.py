"""Check that bags are what indexed MCAP and rosbag2 readers need, as `mcap doctor --strict-message-order` does.

    mtaps check BAG [BAG ...]

Fails (exit 1, one line per problem) on: messages out of log-time order; a message outside a chunk or
before its channel; a chunk whose sizes, CRC or start and end times disagree with its records; a chunk
without its message indexes, or indexes that do not list exactly its messages; a missing or wrong chunk
index, metadata index or summary offset; statistics that disagree with the file's contents; schemas or
channels missing from the summary; a file without a footer (its writer died: `mtaps recover` it); and for
a bag directory, a metadata.yaml whose counts differ from the file's (rosbags then reads nothing).
Exit 2 for a path that is not a bag."""
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.opcode import Opcode
from mcap.records import Channel, Schema

from mtaps_ros.bag import mcapfile
from mtaps_ros.bag.reader import BagReader, BagReadError, read_summary

MAX_SHOWN = 20
GROUP_OPCODES = (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.STATISTICS, Opcode.CHUNK_INDEX, Opcode.METADATA_INDEX,
                 Opcode.ATTACHMENT_INDEX)


@dataclass
class DataSection:
    """What a pass over the data section found, for comparing with the summary."""
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)        # channel id -> messages
    chunks: dict = field(default_factory=dict)        # chunk offset -> (length, ChunkHead, message index offsets, length)
    metadata: list = field(default_factory=list)      # (offset, length, name)
    first_ns: int = None
    last_ns: int = 0
    messages: int = 0


@dataclass
class Check:
    path: Path
    problems: list = field(default_factory=list)
    data: DataSection = field(default_factory=DataSection)
    outside_chunks: int = 0      # messages outside any chunk: one problem, not one per message

    def problem(self, text):
        self.problems.append(text)

    def report(self):
        if not self.problems:
            return (f"{self.path}: ok ({self.data.messages} messages in {len(self.data.chunks)} chunks, indexed, "
                    f"in log-time order)")
        shown = [f"  {p}" for p in self.problems[:MAX_SHOWN]]
        more = [f"  ... and {len(self.problems) - MAX_SHOWN} more"] if len(self.problems) > MAX_SHOWN else []
        return "\n".join([f"{self.path}: {len(self.problems)} problems"] + shown + more)


def check_bag(path):
    """A Check of the bag at `path` (a directory or a bare .mcap): `.problems` is empty when it is sound.
    BagReadError when it is not a bag at all."""
    reader = BagReader(path)
    check = Check(Path(path))
    data = reader.read_bytes()
    check_data_section(check, data)
    try:
        summary = read_summary(data, reader.mcap_path)
    except BagReadError as error:
        check.problem(str(error).removeprefix(f"{reader.mcap_path}: "))
        return check
    if summary is None:
        check.problem("no footer: the file was not closed (its writer died?); `mtaps recover` repairs it")
        return check
    check_summary(check, data, summary)
    if Path(path).is_dir():
        check_metadata_yaml(check, Path(path), summary)
    return check


def check_data_section(check, data):
    walk_data_section(check, data)
    if check.outside_chunks:
        check.problems.insert(0, f"{check.outside_chunks} messages outside chunks: indexed readers miss them")


def walk_data_section(check, data):
    section = check.data
    records = mcapfile.records(data, len(mcapfile.MAGIC))
    first = True
    pending_chunk = None        # (offset, expected message index entries) of the chunk whose indexes follow
    try:
        for record in records:
            if first and record.opcode != Opcode.HEADER:
                check.problem(f"the first record is opcode 0x{record.opcode:02x}, not a Header")
            first = False
            if record.opcode != Opcode.MESSAGE_INDEX and pending_chunk is not None:
                close_chunk_indexes(check, pending_chunk)
                pending_chunk = None
            if record.opcode == Opcode.CHUNK:
                pending_chunk = check_chunk(check, data, record)
            elif record.opcode == Opcode.MESSAGE_INDEX:
                if pending_chunk is None:
                    check.problem(f"a MessageIndex at byte {record.start} follows no chunk")
                    continue
                index = mcapfile.parse(data, record)
                pending_chunk[2][index.channel_id] = (record.start, [tuple(entry) for entry in index.records])
                pending_chunk[3] = record.end
            elif record.opcode == Opcode.MESSAGE:
                check.outside_chunks += 1
                check_message(check, data, record)
            elif record.opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                note_definition(check, mcapfile.parse(data, record))
            elif record.opcode == Opcode.METADATA:
                section.metadata.append((record.start, record.end - record.start,
                                         mcapfile.parse(data, record).name))
            elif record.opcode == Opcode.DATA_END:
                return
            elif record.opcode == Opcode.FOOTER:
                check.problem("a Footer before any DataEnd record")
                return
    except mcapfile.Truncated as error:
        check.problem(f"cut at byte {error.offset} of {len(data)}: {error.reason}")
        return
    except ValueError as error:
        check.problem(str(error))
        return
    check.problem("no DataEnd record: the file was not closed")


def note_definition(check, record):
    known = check.data.schemas if isinstance(record, Schema) else check.data.channels
    if record.id in known and known[record.id] != record:
        check.problem(f"two different {type(record).__name__} records with id {record.id}")
    known[record.id] = record
    if isinstance(record, Channel) and record.schema_id and record.schema_id not in check.data.schemas:
        check.problem(f"channel {record.topic} refers to schema {record.schema_id} before it is defined")


def check_message(check, buffer, record):
    """Order and channel of one message; returns (channel id, log time)."""
    section = check.data
    channel_id, _, log_time, _ = mcapfile.message_head(buffer, record)
    channel = section.channels.get(channel_id)
    if channel is None:
        check.problem(f"a message on channel {channel_id} before any Channel record of that id")
    if log_time < section.last_ns:
        topic = channel.topic if channel else f"channel {channel_id}"
        check.problem(f"log time {log_time} on {topic} is less than the previous message's {section.last_ns} "
                      f"(by {(section.last_ns - log_time) / 1e6:.3f} ms)")
    section.last_ns = max(section.last_ns, log_time)
    section.first_ns = log_time if section.first_ns is None else min(section.first_ns, log_time)
    section.counts[channel_id] = section.counts.get(channel_id, 0) + 1
    section.messages += 1
    return channel_id, log_time


def check_chunk(check, data, record):
    """A chunk's own fields against its records; returns what its message indexes must list."""
    head = mcapfile.chunk_head(data, record.body, record.end)
    where = f"chunk at byte {record.start}"
    if head.records_at + head.records_length != record.end:
        check.problem(f"{where}: its records length {head.records_length} does not fill the record")
    inner = mcapfile.decompress(head.compression, data[head.records_at:record.end], head.uncompressed_size)
    if len(inner) != head.uncompressed_size:
        check.problem(f"{where}: {len(inner)} bytes of records, its uncompressed_size says {head.uncompressed_size}")
    if head.crc and zlib.crc32(inner) != head.crc:
        check.problem(f"{where}: CRC {zlib.crc32(inner):08x} of its records, it says {head.crc:08x}")
    expected, times = {}, []
    try:
        for each in mcapfile.records(inner, 0):
            if each.opcode == Opcode.MESSAGE:
                channel_id, log_time = check_message(check, inner, each)
                expected.setdefault(channel_id, []).append((log_time, each.start))
                times.append(log_time)
            elif each.opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                note_definition(check, mcapfile.parse(inner, each))
            else:
                check.problem(f"{where}: a record of opcode 0x{each.opcode:02x} may not be inside a chunk")
    except mcapfile.Truncated as error:
        check.problem(f"{where}: a broken record inside it ({error.reason})")
    if times and (min(times), max(times)) != (head.start_ns, head.end_ns):
        check.problem(f"{where}: says messages from {head.start_ns} to {head.end_ns}, "
                      f"holds {min(times)} to {max(times)}")
    check.data.chunks[record.start] = [record.end - record.start, head, {}, record.end]
    return [record.start, expected, check.data.chunks[record.start][2], record.end]


def close_chunk_indexes(check, pending):
    """The MessageIndex records after a chunk must list exactly its messages, one per channel."""
    offset, expected, found, indexes_end = pending
    check.data.chunks[offset][3] = indexes_end
    for channel_id, entries in expected.items():
        if channel_id not in found:
            check.problem(f"chunk at byte {offset}: no message index for channel {channel_id}")
        elif sorted(found[channel_id][1]) != sorted(entries):
            check.problem(f"chunk at byte {offset}: the message index of channel {channel_id} does not list "
                          f"its {len(entries)} messages")
    for channel_id in set(found) - set(expected):
        if found[channel_id][1]:
            check.problem(f"chunk at byte {offset}: a message index for channel {channel_id}, which has no "
                          f"message in it")


def check_summary(check, data, summary):
    section = check.data
    for kind, found, known in (("schema", summary.schemas, section.schemas),
                               ("channel", summary.channels, section.channels)):
        for record_id, record in known.items():
            if record_id not in found:
                check.problem(f"{kind} {record_id} is not repeated in the summary")
            elif found[record_id] != record:
                check.problem(f"{kind} {record_id} differs between the data section and the summary")
    check_statistics(check, summary.statistics)
    indexes = {index.chunk_start_offset: index for index in summary.chunk_indexes}
    if len(indexes) != len(summary.chunk_indexes):
        check.problem("several chunk indexes for one chunk")
    for offset, (length, head, found, indexes_end) in section.chunks.items():
        index = indexes.get(offset)
        if index is None:
            check.problem(f"chunk at byte {offset} has no chunk index: indexed readers miss its messages")
            continue
        chunk_end = offset + length
        wanted = {"chunk_length": length, "message_start_time": head.start_ns, "message_end_time": head.end_ns,
                  "compression": head.compression, "compressed_size": head.records_length,
                  "uncompressed_size": head.uncompressed_size, "message_index_length": indexes_end - chunk_end,
                  "message_index_offsets": {channel: at for channel, (at, _) in found.items()}}
        for name, value in wanted.items():
            if getattr(index, name) != value:
                check.problem(f"chunk index of the chunk at byte {offset}: {name} is {getattr(index, name)}, "
                              f"the file says {value}")
    for offset in set(indexes) - set(section.chunks):
        check.problem(f"a chunk index points at byte {offset}, where no chunk starts")
    found_metadata = sorted((i.offset, i.length, i.name) for i in summary.metadata_indexes)
    if found_metadata != sorted(section.metadata):
        check.problem(f"metadata indexes {found_metadata} do not match the metadata records {section.metadata}")
    check_summary_offsets(check, data, summary)


def check_statistics(check, statistics):
    section = check.data
    if statistics is None:
        check.problem("no Statistics record in the summary")
        return
    wanted = {"message_count": section.messages, "schema_count": len(section.schemas),
              "channel_count": len(section.channels), "chunk_count": len(section.chunks),
              "metadata_count": len(section.metadata)}
    if section.messages:
        wanted.update(message_start_time=section.first_ns, message_end_time=section.last_ns)
    for name, value in wanted.items():
        if getattr(statistics, name) != value:
            check.problem(f"statistics: {name} is {getattr(statistics, name)}, the file holds {value}")
    for channel_id in set(section.counts) | set(statistics.channel_message_counts):
        said, held = statistics.channel_message_counts.get(channel_id, 0), section.counts.get(channel_id, 0)
        if said != held:
            check.problem(f"statistics: channel {channel_id} has {said} messages, the file holds {held}")


def check_summary_offsets(check, data, summary):
    footer = summary.footer
    end = len(data) - len(mcapfile.MAGIC) - mcapfile.FOOTER_SIZE
    if footer.summary_start == 0:
        check.problem("the footer points at no summary section")
        return
    groups = {}
    first_offset = None
    for record in mcapfile.records(data, footer.summary_start, end):
        if record.opcode == Opcode.SUMMARY_OFFSET:
            first_offset = record.start if first_offset is None else first_offset
            continue
        start, stop = groups.get(record.opcode, (record.start, record.end))
        groups[record.opcode] = (min(start, record.start), max(stop, record.end))
    if first_offset is None:
        check.problem("no summary offsets")
    elif footer.summary_offset_start != first_offset:
        check.problem(f"the footer's summary_offset_start is {footer.summary_offset_start}, "
                      f"the summary offsets start at {first_offset}")
    offsets = {o.group_opcode: (o.group_start, o.group_start + o.group_length) for o in summary.summary_offsets}
    for opcode, span in groups.items():
        if opcode in GROUP_OPCODES and offsets.get(opcode) != span:
            check.problem(f"the summary offset of opcode 0x{opcode:02x} records is {offsets.get(opcode)}, "
                          f"they lie at {span}")
    if footer.summary_crc:
        crc = mcapfile.footer_crc(data[footer.summary_start:end], footer.summary_start, footer.summary_offset_start)
        if crc != footer.summary_crc:
            check.problem(f"summary CRC {crc:08x}, the footer says {footer.summary_crc:08x}")


def check_metadata_yaml(check, bag_dir, summary):
    """metadata.yaml must count what the file holds: rosbags trusts it and reads nothing when it does not."""
    try:
        info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        listed = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
        total = info["message_count"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
        check.problem(f"metadata.yaml: unreadable ({type(error).__name__})")
        return
    counts = {channel.topic: check.data.counts.get(channel_id, 0)
              for channel_id, channel in check.data.channels.items()}
    if total != check.data.messages:
        check.problem(f"metadata.yaml: message_count {total}, the file holds {check.data.messages}")
    if listed != counts:
        differ = sorted(t for t in set(listed) | set(counts) if listed.get(t) != counts.get(t))
        check.problem(f"metadata.yaml: the message counts of {', '.join(differ)} differ from the file's")


def configure(parser):
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag directories or bare .mcap files")


def run(args):
    status = 0
    for path in args.bags:
        try:
            check = check_bag(path)
        except (BagReadError, OSError) as error:
            print(f"mtaps check: {error}", file=sys.stderr)
            status = 2
            continue
        print(check.report())
        if check.problems and status == 0:
            status = 1
    return status
