"""Repair a bag whose writer died without closing it (kill -9, power loss, a full disk).

    mtaps recover bags/NAME

Every whole message is kept, byte for byte, with its channel's schema, QoS and type hash, the whole
messages of a chunk cut by the crash included (as `mcap recover` keeps them). The file is rewritten as the
writer writes it (chunked and indexed, messages in log-time order, the chunks' compression kept) with a
summary and a closing `rosbag2` record, metadata.yaml is rebuilt from it, and the damaged file is kept next
to it as NAME_0.mcap.damaged (or .damaged.2, ... when that exists). The report says what was kept per topic
and what was lost: the incomplete record at the end (and its topic when its header survived), plus whatever
the writer held in memory after its last flush, which never reached the disk. A bag that is already whole
is left alone. Exit code 1 when the file had messages but none could be kept."""
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import Channel, Message, Schema

from mtaps_ros.bag.reader import BagReader, BagReadError, topic_record
from mtaps_ros.bag.writer import BagWriter, bag_metadata, write_metadata_yaml

DAMAGED_SUFFIX = ".damaged"
# A Message record starts: opcode (1 byte), record length (8), channel id (uint16).
_CHANNEL_ID_END = 1 + 8 + 2


@dataclass
class Recovery:
    bag: Path
    was_whole: bool
    kept: dict = field(default_factory=dict)      # topic -> messages kept
    first_ns: int = 0
    last_ns: int = 0
    lost_bytes: int = 0
    lost_record: str = ""                          # what the incomplete tail record was, when known
    damaged_copy: Path = None

    @property
    def kept_nothing(self):
        """Data was lost and not one message could be kept."""
        return not self.was_whole and self.lost_bytes > 0 and not sum(self.kept.values())

    def report(self):
        if self.was_whole:
            return f"{self.bag}: already whole (closed by its writer); nothing to repair"
        total = sum(self.kept.values())
        lines = [(f"{self.bag}: repaired; kept {total} messages" if total or not self.lost_bytes else
                  f"{self.bag}: nothing recovered: no whole message before the cut")
                 + (f" from {self.first_ns} to {self.last_ns} ns ({(self.last_ns - self.first_ns) / 1e9:.3f} s)"
                    if total else "")]
        lines += [f"  {topic}: {count}" for topic, count in sorted(self.kept.items())]
        lost = f"lost: {self.lost_bytes} bytes of an incomplete record at the end" if self.lost_bytes else \
            "lost: no partial record (the file ends on a whole record)"
        lines.append(lost + (f" ({self.lost_record})" if self.lost_record else ""))
        lines.append("  and whatever the writer had not flushed when it died (at most its flush period)")
        lines.append(f"  the damaged file is kept as {self.damaged_copy}")
        return "\n".join(lines)


def describe_head(head, channels):
    """What an incomplete record was, from its surviving first bytes (opcode, length, channel id)."""
    if not head:
        return ""
    if head[0] != Opcode.MESSAGE:
        return f"a record of opcode 0x{head[0]:02x}"
    if len(head) < _CHANNEL_ID_END:
        return "a message on an unknown topic"
    channel = channels.get(int.from_bytes(head[9:11], "little"))
    return f"one message on {channel.topic}" if channel else "a message on an unknown channel"


def describe_tail(reader, channels):
    """What was cut at the end of the file: a record, or a chunk and the record cut inside it."""
    salvaged = reader.salvaged_chunk
    if salvaged is None:
        with open(reader.mcap_path, "rb") as stream:
            stream.seek(reader.cut.offset)
            return describe_head(stream.read(_CHANNEL_ID_END), channels)
    inside = describe_head(salvaged.tail_head, channels)
    kind = f"a {salvaged.compression}" if salvaged.compression else "an uncompressed"
    return (f"{kind} chunk cut after {salvaged.cut_bytes} bytes; its {salvaged.messages} whole "
            f"messages kept" + (f", then {inside} cut" if inside else ""))


def rewrite(reader, out_dir):
    """Copy every whole record of `reader` into a new bag at out_dir, messages in log-time order (a stable
    sort: a bag written out of order comes out in order); returns (writer, channels by id)."""
    schemas, channels, messages, compression = {}, {}, [], "none"
    for record in reader.records():
        if isinstance(record, Message):
            messages.append(record)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
    compressions = reader.chunk_compressions
    if compressions:
        compression = compressions[0] or "none"
    messages.sort(key=lambda message: message.log_time)
    with BagWriter(out_dir, flush_interval_s=None, compression=compression) as writer:
        for record in channels.values():
            schema = schemas.get(record.schema_id)
            writer.copy_channel(topic_record(record, schema), schema.data.decode() if schema else "")
        for message in messages:
            writer.write(channels[message.channel_id].topic, message.data, message.log_time, message.publish_time)
    return writer, channels


def free_damaged_name(mcap_path):
    """NAME_0.mcap.damaged, or the first NAME_0.mcap.damaged.N that does not exist: never overwrite one."""
    candidate = mcap_path.with_name(mcap_path.name + DAMAGED_SUFFIX)
    number = 2
    while candidate.exists():
        candidate = mcap_path.with_name(f"{mcap_path.name}{DAMAGED_SUFFIX}.{number}")
        number += 1
    return candidate


def recover(bag):
    """Repair `bag` (a bag directory or a bare .mcap) in place; returns what was kept and lost."""
    bag = Path(bag)
    reader = BagReader(bag)
    mcap_path = reader.mcap_path
    metadata_path = mcap_path.parent / "metadata.yaml"
    needs_metadata = bag.is_dir()
    if reader.is_complete():
        if not needs_metadata or metadata_path.exists():
            return Recovery(bag, was_whole=True)
    work_dir = mcap_path.parent / f".recover-{os.getpid()}"
    rebuilt_dir = work_dir / mcap_path.stem.removesuffix("_0")
    try:
        writer, channels = rewrite(reader, rebuilt_dir)
        damaged_copy = free_damaged_name(mcap_path)
        os.replace(mcap_path, damaged_copy)
        os.replace(writer.mcap_path, mcap_path)
    finally:
        shutil.rmtree(work_dir, ignore_errors=True)
    topics = list(writer.topics.values())
    if needs_metadata:
        write_metadata_yaml(mcap_path.parent, bag_metadata(mcap_path.name, topics, writer.start_ns or 0,
                                                           writer.end_ns))
    cut = reader.cut
    return Recovery(bag, was_whole=False, kept={t.topic: t.message_count for t in topics},
                    first_ns=writer.start_ns or 0, last_ns=writer.end_ns,
                    lost_bytes=cut.lost_bytes if cut else 0,
                    lost_record=describe_tail(reader, channels) if cut and cut.lost_bytes else "",
                    damaged_copy=damaged_copy)


def configure(parser):
    parser.add_argument("bag", help="the bag directory (bags/NAME) or a bare .mcap file to repair")


def run(args):
    try:
        recovery = recover(args.bag)
    except (BagReadError, OSError) as error:
        print(f"mtaps recover: {error}", file=sys.stderr)
        return 2
    print(recovery.report())
    return 1 if recovery.kept_nothing else 0
