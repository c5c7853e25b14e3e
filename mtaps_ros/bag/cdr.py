"""Fast CDR decoders for reading bags, built once per schema from the message definitions exactly as
mcap-ros2-support splits and parses them. mcap-ros2-support's own decoder builds a new class and formats
the whole definition text for every message it decodes (about 0.25 ms for a LearnerStatus); these read
each field with one struct call into a class made once per type, so `mtaps score` decodes at the speed of
an independent reader. Output matches mcap-ros2-support's field for field (test/test_bag_io.py checks it);
definitions with types outside the fast path (wstring, bounded strings, byte, char) return None, and the
reader then uses mcap-ros2-support's decoder."""
import struct
from collections import namedtuple

from mcap_ros2._dynamic import TimeDefinition, _for_each_msgdef   # what mcap-ros2-support decodes with

# CDR primitive -> struct format (sizes are alignments too)
_FORMATS = {"bool": "?", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I",
            "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}
_UINT32 = struct.Struct("<I")
_ENCAPSULATION = 4      # CDR header; alignment counts from the end of it
_LITTLE_ENDIAN = 1      # second byte of the header: CDR_LE


class Unsupported(Exception):
    """A definition the fast path does not decode."""


def _align(offset, size):
    return offset + (-(offset - _ENCAPSULATION)) % size


def _read_string(data, offset):
    offset = _align(offset, 4)
    (length,) = _UINT32.unpack_from(data, offset)
    start = offset + 4
    return data[start:start + length - 1].decode(), start + length


def _read_count(data, offset):
    offset = _align(offset, 4)
    return _UINT32.unpack_from(data, offset)[0], offset + 4


def _primitive_reader(type_name):
    fmt = _FORMATS[type_name]
    single = struct.Struct("<" + fmt)
    size = single.size

    def read(data, offset):
        offset = _align(offset, size)
        return single.unpack_from(data, offset)[0], offset + size
    return read, fmt, size


def _array_reader(element_fmt, size, fixed_length):
    def read(data, offset):
        count, offset = (fixed_length, offset) if fixed_length is not None else _read_count(data, offset)
        if count == 0:
            return [], offset
        offset = _align(offset, size)
        return list(struct.unpack_from(f"<{count}{element_fmt}", data, offset)), offset + count * size
    return read


def _sequence_reader(read_element, fixed_length):
    def read(data, offset):
        count, offset = (fixed_length, offset) if fixed_length is not None else _read_count(data, offset)
        values = []
        for _ in range(count):
            value, offset = read_element(data, offset)
            values.append(value)
        return values, offset
    return read


def _field_reader(field_type, readers):
    """The reader of one field: (data, offset) -> (value, next offset)."""
    if field_type.is_primitive_type():
        name = field_type.type
        if name == "string" and field_type.string_upper_bound is None:
            element = _read_string
        elif name in _FORMATS:
            element, fmt, size = _primitive_reader(name)
            if field_type.is_array and not field_type.is_upper_bound:
                return _array_reader(fmt, size, field_type.array_size if field_type.is_fixed_size_array() else None)
        else:
            raise Unsupported(name)
    else:
        key = f"{field_type.pkg_name}/{field_type.type}"
        if key not in readers:
            raise Unsupported(key)
        element = readers[key]
    if not field_type.is_array:
        return element
    if field_type.is_upper_bound:
        raise Unsupported(f"{field_type} (bounded sequence)")
    return _sequence_reader(element, field_type.array_size if field_type.is_fixed_size_array() else None)


def _message_reader(name, fields):
    cls = namedtuple(name.split("/")[-1], [field_name for field_name, _ in fields])
    field_readers = [reader for _, reader in fields]

    def read(data, offset):
        values = []
        for read_field in field_readers:
            value, offset = read_field(data, offset)
            values.append(value)
        return cls._make(values), offset
    return read


def _nested_types(spec):
    return {f"{f.type.pkg_name}/{f.type.type}" for f in spec.fields if not f.type.is_primitive_type()}


def decoder(schema_name, schema_text, fallback):
    """bytes -> decoded message for `schema_name` (pkg/msg/Type). None when the definition has a type the
    fast path does not handle; `fallback` (mcap-ros2-support's decoder) takes big-endian payloads."""
    specs = {"builtin_interfaces/Time": TimeDefinition, "builtin_interfaces/Duration": TimeDefinition}

    def collect(full_name, short_name, spec):
        specs[full_name] = specs[short_name] = spec

    _for_each_msgdef(schema_name, schema_text, collect)
    readers = {}
    pending = dict(specs)
    try:
        while pending:      # build each type once its nested types are built
            ready = [name for name, spec in pending.items() if _nested_types(spec) <= set(readers)]
            if not ready:
                raise Unsupported(f"unresolved types {sorted(pending)}")
            for name in ready:
                spec = pending.pop(name)
                if not spec.fields:
                    raise Unsupported(f"{name} (empty message)")
                readers[name] = _message_reader(name, [(f.name, _field_reader(f.type, readers)) for f in spec.fields])
    except Unsupported:
        return None
    root = readers[schema_name]
    return lambda data: root(data, _ENCAPSULATION)[0] if data[1] == _LITTLE_ENDIAN else fallback(data)
