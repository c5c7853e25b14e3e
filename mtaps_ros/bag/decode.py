"""A faster CDR decoder factory for scoring, built from mcap-ros2-support's own parts: its parse of a bag's
`ros2msg` schema text and its CdrReader, compiled once per schema into a list of field readers.

Why: the library's generic decoder builds a new class for every message and reads numeric arrays one
element at a time, which kept `mtaps score` at half the speed of rosbags. Here each message type is one
namedtuple class made once, and a numeric array is one struct call. Messages decode to the same values
as with mcap_ros2.decoder.DecoderFactory (test_score_decode checks every message of a bag)."""
import functools
import struct
from collections import namedtuple

from mcap.decoder import DecoderFactory
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_ros2._cdr import CdrReader
from mcap_ros2._dynamic import ARRAY_PARSERS, FIELD_PARSERS, _for_each_msgdef

# struct codes of the numeric element types; byte/uint8 arrays stay bytes and bool arrays lists of bool,
# as the library returns them.
NUMERIC_CODES = {"char": "b", "int8": "b", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I",
                 "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}


def array_length(field_type):
    """A reader of the element count: fixed by the type, or the sequence's uint32 prefix."""
    if field_type.is_fixed_size_array() and field_type.array_size is not None:
        size = field_type.array_size
        return lambda reader: size
    return CdrReader.sequence_length


def numeric_array(code, read_length):
    size = struct.calcsize(code)

    def read(reader):
        length = read_length(reader)
        if length == 0:
            return []
        reader._align(size)
        values = struct.unpack_from(f"{'<' if reader.little_endian else '>'}{length}{code}", reader.data, reader.offset)
        reader.offset += size * length
        return list(values)
    return read


def field_reader(field_type, msgdefs, compiled):
    """One field's reader(CdrReader) -> value, in the library's order of reads and alignments."""
    if not field_type.is_primitive_type():
        nested = message_reader(msgdefs, f"{field_type.pkg_name}/{field_type.type}", compiled)
        if not field_type.is_array:
            return nested
        read_length = array_length(field_type)
        return lambda reader: [nested(reader) for _ in range(read_length(reader))]
    if not field_type.is_array:
        return FIELD_PARSERS[field_type.type]
    read_length = array_length(field_type)
    if field_type.type in NUMERIC_CODES:
        return numeric_array(NUMERIC_CODES[field_type.type], read_length)
    parse = ARRAY_PARSERS[field_type.type]
    return lambda reader: parse(reader, read_length(reader))


def message_reader(msgdefs, name, compiled):
    """reader(CdrReader) -> namedtuple of the message `name`, compiled once per name."""
    if name in compiled:
        return compiled[name]
    msgdef = msgdefs.get(name)
    if msgdef is None:
        raise ValueError(f"no definition of {name} in the schema")
    if not msgdef.fields:      # ROS 2 gives an empty message one uint8 member on the wire
        def read_empty(reader):
            reader.uint8()
            return message_class()
        message_class = namedtuple(msgdef.msg_name, [])
        compiled[name] = read_empty
        return read_empty
    message_class = namedtuple(msgdef.msg_name, [field.name for field in msgdef.fields])
    readers = []

    def read(reader):
        return message_class._make([read_field(reader) for read_field in readers])
    compiled[name] = read       # before the fields: a type may (indirectly) contain itself
    readers.extend(field_reader(field.type, msgdefs, compiled) for field in msgdef.fields)
    return read


@functools.lru_cache(maxsize=256)
def compile_schema(schema_name, schema_text):
    """decode(CDR bytes) -> namedtuple for a `ros2msg` schema (the type and its dependencies); compiled once
    per process for each schema text, however many bags carry it."""
    msgdefs = {}

    def add(full_name, short_name, msgdef):
        msgdefs[full_name] = msgdefs[short_name] = msgdef
    _for_each_msgdef(schema_name, schema_text, add)
    read = message_reader(msgdefs, schema_name, {})
    return lambda data: read(CdrReader(data))


class FastDecoderFactory(DecoderFactory):
    """An mcap DecoderFactory for `cdr` messages with `ros2msg` schemas, one compiled decoder per schema."""

    def __init__(self):
        self._decoders = {}

    def decoder_for(self, message_encoding, schema):
        if message_encoding != MessageEncoding.CDR or schema is None or schema.encoding != SchemaEncoding.ROS2:
            return None
        if schema.id not in self._decoders:
            self._decoders[schema.id] = compile_schema(schema.name, schema.data.decode())
        return self._decoders[schema.id]
