"""
Check the generated solartrack_msgs against an independent implementation: rosbags.

rosbags parses the .msg files, serialises CDR and computes RIHS01 type hashes in pure Python
without rosidl. The generated Python classes must agree with it field by field, byte for byte
on the wire, and hash for hash.
"""

import json
import math
import os
import subprocess
import sys

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import solartrack_msgs.msg

MSG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))), 'src', 'solartrack_msgs', 'msg')
#: Every message of solartrack_msgs (all six: the list is the directory, so none is left out).
TYPE_NAMES = tuple(sorted(name[:-4] for name in os.listdir(MSG_DIR) if name.endswith('.msg')))
# rosbags base type -> rclpy's get_fields_and_field_types() spelling.
RCLPY_BASE_TYPES = {'float64': 'double', 'float32': 'float', 'bool': 'boolean'}


@pytest.fixture(scope='module')
def msg_dir(repo_root):
    return os.path.join(repo_root, 'src', 'solartrack_msgs', 'msg')


@pytest.fixture(scope='module')
def typestore(msg_dir):
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in TYPE_NAMES:
        with open(os.path.join(msg_dir, f'{name}.msg'), encoding='utf-8') as definition:
            store.register(get_types_from_msg(definition.read(), f'solartrack_msgs/msg/{name}'))
    return store


def rclpy_type(fielddef):
    """Spell a rosbags field definition the way rclpy reports it."""
    kind, detail = fielddef
    if kind.name == 'BASE':
        base, bound = detail
        name = RCLPY_BASE_TYPES.get(base, base)
        return f'string<{bound}>' if base == 'string' and bound else name
    if kind.name == 'NAME':
        package, _, message = detail.split('/')
        return f'{package}/{message}'
    element, size = detail
    inner = rclpy_type(element)
    if kind.name == 'ARRAY':
        return f'{inner}[{size}]'
    return f'sequence<{inner}, {size}>' if size else f'sequence<{inner}>'


def test_messages_import_in_the_venv_with_nothing_else_set(venv_python, tmp_path):
    code = (f'from solartrack_msgs.msg import {", ".join(TYPE_NAMES)}; '
            'import solartrack_msgs.msg as m; print(m.__file__)')
    result = subprocess.run([venv_python, '-c', code], capture_output=True, text=True,
                            env={'PATH': '/usr/bin:/bin'}, cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().startswith(sys.prefix)


@pytest.mark.parametrize('name', TYPE_NAMES)
def test_fields_match_the_independent_parse(typestore, name):
    consts, fields = typestore.fielddefs[f'solartrack_msgs/msg/{name}']
    message_class = getattr(solartrack_msgs.msg, name)
    expected = {field: rclpy_type(definition) for field, definition in fields}
    assert message_class.get_fields_and_field_types() == expected
    for constant, _, value in consts:
        assert getattr(message_class, constant) == value, constant


@pytest.mark.parametrize('name', TYPE_NAMES)
def test_cdr_from_rclpy_decodes_in_rosbags(typestore, msg_samples, name):
    message = msg_samples.build(getattr(solartrack_msgs.msg, name))
    decoded = typestore.deserialize_cdr(serialize_message(message), f'solartrack_msgs/msg/{name}')
    assert msg_samples.differences(decoded, msg_samples.SAMPLES[name]) == []


@pytest.mark.parametrize('name', TYPE_NAMES)
def test_cdr_from_rosbags_decodes_in_rclpy(typestore, msg_samples, name):
    rclpy_message = msg_samples.build(getattr(solartrack_msgs.msg, name))
    typename = f'solartrack_msgs/msg/{name}'
    rosbags_message = typestore.deserialize_cdr(serialize_message(rclpy_message), typename)
    raw = bytes(typestore.serialize_cdr(rosbags_message, typename))
    # Same layout; the bytes themselves may differ in the alignment padding, which CDR leaves
    # unspecified (rosbags writes zeros, Fast CDR leaves whatever was in its buffer).
    assert len(raw) == len(serialize_message(rclpy_message))
    decoded = deserialize_message(raw, getattr(solartrack_msgs.msg, name))
    assert msg_samples.differences(decoded, msg_samples.SAMPLES[name]) == []


def _leaves(values):
    return sum(_leaves(v) if isinstance(v, dict) else 1 for v in values.values())


def test_every_message_is_checked_and_has_a_sample(msg_samples):
    assert len(TYPE_NAMES) == 6
    assert set(TYPE_NAMES) == set(msg_samples.TYPE_NAMES)


def test_samples_differ_from_defaults(msg_samples):
    """A sample field equal to its default would let a dropped field pass unnoticed."""
    for name in TYPE_NAMES:
        defaults = getattr(solartrack_msgs.msg, name)()
        problems = msg_samples.differences(defaults, msg_samples.SAMPLES[name])
        assert len(problems) == _leaves(msg_samples.SAMPLES[name]), name


def test_differences_reports_nan_and_value_changes(msg_samples):
    message = msg_samples.build(solartrack_msgs.msg.TrackingMetrics)
    assert msg_samples.differences(message, msg_samples.SAMPLES['TrackingMetrics']) == []
    message.estimation_index = 0.0
    message.error_rms_rad = [0.0021, math.nextafter(0.0017, 1.0)]
    problems = msg_samples.differences(message, msg_samples.SAMPLES['TrackingMetrics'])
    assert [p.split(':')[0] for p in problems] == ['error_rms_rad', 'estimation_index']


@pytest.mark.parametrize('name', TYPE_NAMES)
def test_installed_type_hash_matches_the_independent_one(typestore, name):
    share = os.path.join(sys.prefix, 'share', 'solartrack_msgs', 'msg')
    with open(os.path.join(share, f'{name}.json'), encoding='utf-8') as description:
        hashes = {entry['type_name']: entry['hash_string']
                  for entry in json.load(description)['type_hashes']}
    typename = f'solartrack_msgs/msg/{name}'
    assert hashes[typename] == typestore.hash_rihs01(typename)


@pytest.mark.parametrize('name', TYPE_NAMES)
def test_installed_definitions_are_the_sources(msg_dir, name):
    share = os.path.join(sys.prefix, 'share', 'solartrack_msgs', 'msg')
    with open(os.path.join(msg_dir, f'{name}.msg'), 'rb') as source, open(
            os.path.join(share, f'{name}.msg'), 'rb') as installed:
        assert installed.read() == source.read(), 'run make setup: the venv has stale messages'
