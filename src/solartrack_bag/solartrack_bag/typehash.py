"""
RIHS01 type hashes (REP 2011) of message definitions, without rosidl.

The hash is the SHA-256 of the JSON form of the type description (the root and every referenced
type, sorted by name, default values removed), as ``rosidl_generator_type_description`` (jazzy)
computes it for ``share/<pkg>/msg/<Type>.json``.

Why not rosbags' ``Typestore.hash_rihs01`` (rosbags is a dependency anyway): it gives other
bytes for ``char`` fields. Of the installed messages with a rosidl hash, rosbags 0.11.9 differs
on 5 (std_msgs/Char, rmw_dds_common's Gid and the two that hold one, service_msgs'
ServiceEventInfo); rosidl maps ``char`` to uint8 (rosidl_adapter's MSG -> IDL table), as this
module does. test/bag/test_msgdef.py holds both facts, so a rosbags that agrees shows up.
"""

import hashlib
import json
from pathlib import Path

from solartrack_bag.errors import MsgDefinitionError
from solartrack_bag.msgdef import normalize_type_name

RIHS01_PREFIX = 'RIHS01_'

# type_description_interfaces/msg/FieldType.msg: ids of the value types, .msg names mapped
# through rosidl_adapter's MSG -> IDL table (char is uint8, byte is octet).
_FIELD_TYPE_IDS = {
    'nested': 1,
    'int8': 2, 'uint8': 3, 'char': 3, 'int16': 4, 'uint16': 5, 'int32': 6, 'uint32': 7,
    'int64': 8, 'uint64': 9, 'float32': 10, 'float64': 11, 'bool': 15, 'byte': 16,
    'string': 17, 'wstring': 18,
}
_BOUNDED_STRING_IDS = {'string': 21, 'wstring': 22}
_ARRAY_OFFSETS = {'': 0, 'fixed': 48, 'bounded': 96, 'unbounded': 144}
# rosidl adds this member to a message without fields (C structs cannot be empty).
_EMPTY_MEMBER = {
    'name': 'structure_needs_at_least_one_member',
    'type': {'type_id': 3, 'capacity': 0, 'string_capacity': 0, 'nested_type_name': ''},
}


def _field_type(field_type):
    if field_type.is_nested:
        type_id = _FIELD_TYPE_IDS['nested']
    elif field_type.is_string and field_type.string_bound:
        type_id = _BOUNDED_STRING_IDS[field_type.base]
    else:
        type_id = _FIELD_TYPE_IDS[field_type.base]
    return {
        'type_id': type_id + _ARRAY_OFFSETS[field_type.array],
        'capacity': field_type.size if field_type.array in ('fixed', 'bounded') else 0,
        'string_capacity': field_type.string_bound,
        'nested_type_name': field_type.base if field_type.is_nested else '',
    }


def _individual(definition):
    fields = [
        {'name': field.name, 'type': _field_type(field.field_type)} for field in definition.fields]
    return {'type_name': definition.name, 'fields': fields or [dict(_EMPTY_MEMBER)]}


def type_description(registry, msgtype):
    """
    Return the hashable type description of a message type.

    Parameters
    ----------
    registry : MsgRegistry
        Where the definitions come from.
    msgtype : str
        Type name.

    Returns
    -------
    dict
        ``{'type_description': ..., 'referenced_type_descriptions': [...]}`` without default
        values, key order as rosidl writes it.

    """
    closure = registry.closure(msgtype)
    root = normalize_type_name(msgtype)
    return {
        'type_description': _individual(closure[root]),
        'referenced_type_descriptions': [
            _individual(closure[name]) for name in sorted(closure) if name != root],
    }


def rihs01(registry, msgtype):
    """
    Compute the RIHS01 hash of a message type.

    Parameters
    ----------
    registry : MsgRegistry
        Where the definitions come from.
    msgtype : str
        Type name.

    Returns
    -------
    str
        ``'RIHS01_'`` followed by 64 hex digits.

    """
    text = json.dumps(
        type_description(registry, msgtype), ensure_ascii=True, allow_nan=False, indent=None,
        separators=(', ', ': '), sort_keys=False)
    return RIHS01_PREFIX + hashlib.sha256(text.encode('utf-8')).hexdigest()


def installed_rihs01(msgtype, search_paths):
    """
    Read the RIHS01 hash of a type from an install's ``share/<pkg>/msg/<Type>.json``.

    Parameters
    ----------
    msgtype : str
        Type name.
    search_paths : sequence of path-like
        Roots laid out like ``share/``.

    Returns
    -------
    str or None
        The hash of the first file found, or None if no root has one.

    Raises
    ------
    MsgDefinitionError
        If a file exists but does not hold the hash.

    """
    name = normalize_type_name(msgtype)
    package, kind, type_name = name.split('/')
    for root in search_paths:
        path = Path(root) / package / kind / f'{type_name}.json'
        if not path.is_file():
            continue
        try:
            content = json.loads(path.read_text(encoding='utf-8'))
            for entry in content['type_hashes']:
                if entry['type_name'] == name:
                    return entry['hash_string']
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise MsgDefinitionError(f'{path}: cannot read the type hash ({error})') from None
        raise MsgDefinitionError(f'{path}: no type hash for {name}')
    return None
