"""A fast CDR decoder factory for scoring: each message type of a bag's `ros2msg` schema is compiled once
into Python source (one function per type, runs of fixed-size fields read by one struct call, numeric
arrays by one call each), from mcap-ros2-support's own parse of the schema text.

Why: the library's generic decoder builds a new class for every message and reads every field through
several calls, which kept `mtaps score` at half the speed of rosbags on long sessions. Messages decode
to the same values as with mcap_ros2.decoder.DecoderFactory (test_score_decode checks every message of a
bag); a schema with a type this compiler does not handle (wstring), or a big-endian message, is decoded
by the library itself."""
import functools
import struct
from collections import namedtuple

from mcap.decoder import DecoderFactory
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_ros2.decoder import DecoderFactory as LibraryDecoderFactory

from mtaps_ros.bag.mcap_ros2_private import for_each_msgdef

# struct code and size of each primitive; bool reads as a bool (nonzero byte), as the library's does
PRIMITIVES = {"bool": "?", "byte": "B", "char": "b", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
              "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}
ENCAPSULATION = 4           # the CDR header; alignment counts from its end
LITTLE_ENDIAN_KINDS = (1, 3)   # CDR_LE, PL_CDR_LE


class Unsupported(Exception):
    """A field type the compiler leaves to the library."""


def size_of(code):
    return struct.calcsize(code)


class Compiler:
    """Python source for the readers of one schema's types: read_N(data, o) -> (namedtuple, o). Field values
    are local variables; a type's value is built at its end with tuple.__new__ (no namedtuple __new__)."""

    def __init__(self, msgdefs):
        self.msgdefs = msgdefs
        self.numbers = {}       # type name -> N of its read_N
        self.classes = {}       # type name -> name of its namedtuple class
        self.namespace = {"unpack_from": struct.unpack_from, "new": tuple.__new__}
        self.sources = []

    def msgdef(self, name):
        msgdef = self.msgdefs.get(name)
        if msgdef is None:
            raise ValueError(f"no definition of {name} in the schema")
        return msgdef

    def type_class(self, name):
        """The name of the namedtuple class of a type in the generated code."""
        if name not in self.classes:
            self.classes[name] = f"T{len(self.classes)}"
            self.namespace[self.classes[name]] = namedtuple(self.msgdef(name).msg_name,
                                                            [f.name for f in self.msgdef(name).fields])
        return self.classes[name]

    def reader(self, name):
        """The name of read_N(data, o) -> (value, o) for a type (for arrays of it and the entry point)."""
        if name not in self.numbers:
            number = self.numbers[name] = len(self.numbers)
            lines, value = self.body(name, "v")
            self.sources.append("\n".join([f"def read_{number}(data, o):"] + ["    " + line for line in lines]
                                          + [f"    return {value}, o"]))
        return f"read_{self.numbers[name]}"

    def body(self, name, prefix):
        """(lines that read a `name` at o into variables starting with `prefix`, the expression of its value).
        A nested message that is not an array is read inline: no call per level."""
        msgdef = self.msgdef(name)
        lines, values = [], []
        if not msgdef.fields:          # ROS 2 gives an empty message one uint8 member on the wire
            lines.append("o += 1")
        run = []                       # a run of fixed-size fields read by one struct call

        def end_run():
            if run:
                codes = "".join(PRIMITIVES[t] for t, _ in run)
                align = size_of(PRIMITIVES[run[0][0]])
                if align > 1:
                    lines.append(f"o += -(o - {ENCAPSULATION}) & {align - 1}")
                lines.append(f"{', '.join(v for _, v in run)}, = unpack_from('<{codes}', data, o)")
                lines.append(f"o += {struct.calcsize('<' + codes)}")
                run.clear()
        for index, field in enumerate(msgdef.fields):
            value = f"{prefix}{index}"
            kind = field.type
            if kind.is_primitive_type() and not kind.is_array and kind.type in PRIMITIVES:
                size = size_of(PRIMITIVES[kind.type])
                if run and size > size_of(PRIMITIVES[run[-1][0]]):
                    end_run()          # sizes that do not shrink may need padding between them
                run.append((kind.type, value))
                values.append(value)
                continue
            end_run()
            if not kind.is_primitive_type() and not kind.is_array:
                nested, expression = self.body(f"{kind.pkg_name}/{kind.type}", f"{value}_")
                lines += nested
                values.append(expression)
                continue
            lines += self.field(kind, value)
            values.append(value)
        end_run()
        return lines, f"new({self.type_class(name)}, ({''.join(v + ', ' for v in values)}))"

    def length(self, kind):
        """Lines that set n, the element count of an array field."""
        if kind.is_fixed_size_array() and kind.array_size is not None:
            return [f"n = {kind.array_size}"]
        return ["o += -(o - 4) & 3", "n, = unpack_from('<I', data, o)", "o += 4"]

    def field(self, kind, value):
        """Lines that read an array or string field into `value`."""
        if not kind.is_primitive_type():
            read = self.reader(f"{kind.pkg_name}/{kind.type}")
            return self.length(kind) + [f"{value} = []", "for _ in range(n):", f"    item, o = {read}(data, o)",
                                        f"    {value}.append(item)"]
        if kind.type == "string":
            read = ["o += -(o - 4) & 3", "m, = unpack_from('<I', data, o)",
                    "s = data[o + 4:o + 3 + m].decode() if m > 1 else ''", "o += 4 + m"]
            if not kind.is_array:
                return read[:2] + [f"{value} = data[o + 4:o + 3 + m].decode() if m > 1 else ''", "o += 4 + m"]
            return self.length(kind) + [f"{value} = []", "for _ in range(n):"] + \
                ["    " + line for line in read] + [f"    {value}.append(s)"]
        code = PRIMITIVES.get(kind.type)
        if code is None:
            raise Unsupported(kind.type)
        if code == "B":                # byte and uint8 arrays are bytes, as the library returns them
            return self.length(kind) + [f"{value} = bytes(data[o:o + n])", "o += n"]
        size = size_of(code)
        return self.length(kind) + [
            "if n:", f"    o += -(o - {ENCAPSULATION}) & {size - 1}" if size > 1 else "    pass",
            f"    {value} = list(unpack_from(f'<{{n}}{code}', data, o))", f"    o += {size} * n",
            "else:", f"    {value} = []"]

    def compile(self, name):
        entry = self.reader(name)
        exec("\n\n".join(self.sources), self.namespace)   # noqa: S102 (our own generated source)
        return self.namespace[entry]


@functools.lru_cache(maxsize=256)
def compile_schema(schema_name, schema_text):
    """decode(CDR bytes) -> namedtuple for a `ros2msg` schema (the type and its dependencies); compiled once
    per process for each schema text, however many bags carry it. None when the compiler cannot."""
    msgdefs = {}

    def add(full_name, short_name, msgdef):
        msgdefs[full_name] = msgdefs[short_name] = msgdef
    for_each_msgdef(schema_name, schema_text, add)
    try:
        read = Compiler(msgdefs).compile(schema_name)
    except Unsupported:
        return None

    def decode(data):
        return read(data, ENCAPSULATION)[0]
    return decode


class FastDecoderFactory(DecoderFactory):
    """An mcap DecoderFactory for `cdr` messages with `ros2msg` schemas, one compiled decoder per schema."""

    def __init__(self):
        self._decoders = {}
        self._library = LibraryDecoderFactory()

    def decoder_for(self, message_encoding, schema):
        if message_encoding != MessageEncoding.CDR or schema is None or schema.encoding != SchemaEncoding.ROS2:
            return None
        if schema.id not in self._decoders:
            library = self._library.decoder_for(message_encoding, schema)
            fast = compile_schema(schema.name, schema.data.decode())
            if fast is None:
                self._decoders[schema.id] = library
            else:
                def decode(data, fast=fast, library=library):
                    return fast(data) if data[1] in LITTLE_ENDIAN_KINDS else library(data)
                self._decoders[schema.id] = decode
        return self._decoders[schema.id]
