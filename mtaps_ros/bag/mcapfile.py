"""MCAP records at the byte level, as the bag writer, reader, recovery and check need them.

Why not the `mcap` library's readers alone: its StreamReader builds a record object for every message and
gives up on a cut chunk, and its Writer can only close a chunk when it is full. Here the record framing is
walked over bytes in memory (a message is only unpacked when its channel is wanted), a chunk cut by a crash
still yields its whole records, and the rarer records are parsed and built by the library's own
`mcap.records` classes."""
import io
import struct
import zlib
from typing import Iterator, NamedTuple

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, MessageIndex, Metadata, MetadataIndex,
                          Schema, Statistics, SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"
RECORD_HEAD = struct.Struct("<BQ")                  # opcode, content length
MESSAGE_HEAD = struct.Struct("<HIQQ")               # channel id, sequence, log time, publish time
MESSAGE_RECORD_HEAD = struct.Struct("<BQHIQQ")      # both, as a Message record starts
FOOTER_SIZE = RECORD_HEAD.size + 8 + 8 + 4
# A Chunk's content before its records: start time, end time, uncompressed size, CRC, then compression (string)
CHUNK_FIXED = struct.Struct("<QQQI")

PARSERS = {Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
           Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.MESSAGE_INDEX: MessageIndex.read,
           Opcode.CHUNK_INDEX: ChunkIndex.read, Opcode.STATISTICS: Statistics.read, Opcode.METADATA: Metadata.read,
           Opcode.METADATA_INDEX: MetadataIndex.read, Opcode.SUMMARY_OFFSET: SummaryOffset.read,
           Opcode.DATA_END: DataEnd.read}


class Truncated(Exception):
    """The bytes end inside a record (or hold a record that cannot be one): what a crash leaves."""

    def __init__(self, offset, reason):
        super().__init__(reason)
        self.offset = offset       # where the incomplete record starts
        self.reason = reason


class RawRecord(NamedTuple):
    opcode: int
    start: int       # offset of the opcode byte
    body: int        # offset of the content
    end: int         # offset after the content


def records(data, start, end=None) -> Iterator[RawRecord]:
    """Every whole record of data[start:end]; raises Truncated at one that does not fit."""
    end = len(data) if end is None else end
    offset = start
    unpack = RECORD_HEAD.unpack_from
    while offset < end:
        if offset + RECORD_HEAD.size > end:
            raise Truncated(offset, f"record header cut after {end - offset} of {RECORD_HEAD.size} bytes")
        opcode, length = unpack(data, offset)
        body = offset + RECORD_HEAD.size
        if body + length > end:
            raise Truncated(offset, f"record of opcode 0x{opcode:02x} cut after {end - body} of {length} bytes")
        yield RawRecord(opcode, offset, body, body + length)
        offset = body + length


def whole_records_end(data, start, end):
    """The offset where the whole records of data[start:end] end (end itself when none is cut)."""
    unpack = RECORD_HEAD.unpack_from
    offset = start
    while offset + RECORD_HEAD.size <= end:
        following = offset + RECORD_HEAD.size + unpack(data, offset)[1]
        if following > end:
            break
        offset = following
    return offset


def parse(data, record):
    """The `mcap.records` object of a non-message record (any Python error of a garbled one is a ValueError)."""
    try:
        return PARSERS[record.opcode](ReadDataStream(io.BytesIO(data[record.body:record.end])))
    except Exception as error:    # struct.error, UnicodeDecodeError, EndOfFile
        raise ValueError(f"bad record of opcode 0x{record.opcode:02x} at byte {record.start}: {error}") from None


def message_head(data, record):
    """(channel id, sequence, log time, publish time) of a Message record."""
    return MESSAGE_HEAD.unpack_from(data, record.body)


class ChunkHead(NamedTuple):
    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str
    records_length: int
    records_at: int        # offset of the (compressed) records in the file


def chunk_head(data, record_body, end):
    """The fields of a Chunk before its records; ValueError when they are not all there."""
    fixed_end = record_body + CHUNK_FIXED.size
    if fixed_end + 4 > end:
        raise ValueError("chunk header cut")
    start_ns, end_ns, size, crc = CHUNK_FIXED.unpack_from(data, record_body)
    name_length, = struct.unpack_from("<I", data, fixed_end)
    name_end = fixed_end + 4 + name_length
    if name_end + 8 > end:
        raise ValueError("chunk header cut")
    compression = bytes(data[fixed_end + 4:name_end]).decode("utf-8", "replace")
    records_length, = struct.unpack_from("<Q", data, name_end)
    return ChunkHead(start_ns, end_ns, size, crc, compression, records_length, name_end + 8)


def decompress(compression, payload, size):
    """The records of a chunk; ValueError on an unknown compression or bad data."""
    try:
        if compression == "":
            return bytes(payload)
        if compression == "zstd":
            return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
        if compression == "lz4":
            return lz4.frame.decompress(payload)
    except Exception as error:
        raise ValueError(f"cannot decompress a {compression} chunk: {error}") from None
    raise ValueError(f"unknown chunk compression {compression!r}")


def decompress_prefix(compression, payload):
    """As much of a cut chunk's records as its surviving bytes decompress to (best effort, maybe empty)."""
    if compression == "":
        return bytes(payload)
    try:
        if compression == "zstd":
            return zstandard.ZstdDecompressor().decompressobj().decompress(bytes(payload))
        if compression == "lz4":
            return lz4.frame.LZ4FrameDecompressor().decompress(bytes(payload))
    except Exception:
        return b""
    return b""


def compress(compression, records_bytes):
    if compression == "zstd":
        return zstandard.ZstdCompressor(level=1).compress(records_bytes)
    if compression == "lz4":
        return lz4.frame.compress(records_bytes)
    return records_bytes


def message_record(channel_id, sequence, log_time_ns, publish_time_ns, data):
    return MESSAGE_RECORD_HEAD.pack(Opcode.MESSAGE, MESSAGE_HEAD.size + len(data), channel_id, sequence,
                                    log_time_ns, publish_time_ns) + data


def serialize(*mcap_records):
    """The bytes of `mcap.records` objects, one after another."""
    builder = RecordBuilder()
    for record in mcap_records:
        record.write(builder)
    return builder.end()


def footer_crc(summary, summary_start, summary_offset_start):
    """The Footer's summary_crc: CRC32 of the summary section and the Footer's fields before the CRC."""
    crc = zlib.crc32(summary)
    return zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start), crc)


def read_footer(data):
    """The Footer of a complete file, else None."""
    if len(data) < 2 * len(MAGIC) + FOOTER_SIZE or data[-len(MAGIC):] != MAGIC:
        return None
    start = len(data) - len(MAGIC) - FOOTER_SIZE
    opcode, length = RECORD_HEAD.unpack_from(data, start)
    if opcode != Opcode.FOOTER or length != FOOTER_SIZE - RECORD_HEAD.size:
        return None
    return parse(data, RawRecord(opcode, start, start + RECORD_HEAD.size, start + FOOTER_SIZE))
