"""Message definitions: parsing, lookup, rosbag2 schema text and type hashes."""

import json
from pathlib import Path
import re
import sys

import pytest
from solartrack_bag.msgdef import (
    DELIMITER,
    MsgRegistry,
    normalize_type_name,
    parse_msg,
    split_schema_text,
)
from solartrack_bag.typehash import installed_rihs01, rihs01

REPO = Path(__file__).resolve().parents[2]
SHARE = Path(sys.prefix) / 'share'
SOURCE = REPO / 'src'
OUR_TYPES = ('ControllerState', 'Energy', 'SunReference', 'SupervisorMode', 'TrackingMetrics',
             'WindSpeed')


def _file_text(root, msgtype):
    package, _, name = msgtype.split('/')
    return (root / package / 'msg' / f'{name}.msg').read_bytes().decode('utf-8')


def test_parse_joint_state():
    text = _file_text(SHARE, 'sensor_msgs/msg/JointState')
    definition = parse_msg(text, 'sensor_msgs/JointState')
    assert definition.name == 'sensor_msgs/msg/JointState'
    assert [field.name for field in definition.fields] == [
        'header', 'name', 'position', 'velocity', 'effort']
    header, name, position = definition.fields[:3]
    assert header.field_type.base == 'std_msgs/msg/Header' and not header.field_type.array
    assert name.field_type.base == 'string' and name.field_type.array == 'unbounded'
    assert position.field_type.base == 'float64' and position.field_type.array == 'unbounded'


def test_parse_constants_types_and_bounds():
    text = '\n'.join([
        'uint8 MODE_TRACK = 0   # spaces around =',
        'string GREETING="a # not a comment"',
        'float64[2] q_rad  # fixed array',
        'string<=8[<=3] labels',
        'Header header  # bare name: same package',
        'int32 count 5',
        'bool ON=true'])
    definition = parse_msg(text, 'demo_msgs/msg/Demo')
    assert [(c.name, c.value) for c in definition.constants] == [
        ('MODE_TRACK', 0), ('GREETING', 'a # not a comment'), ('ON', True)]
    q_rad, labels, header, count = definition.fields
    assert (q_rad.field_type.array, q_rad.field_type.size) == ('fixed', 2)
    labels_type = labels.field_type
    assert (labels_type.array, labels_type.size, labels_type.string_bound) == ('bounded', 3, 8)
    assert header.field_type.base == 'demo_msgs/msg/Header'
    assert count.default == '5'


@pytest.mark.parametrize('text', ['float64', 'float64 x[', 'float64 2x', 'int8 a\nint8 a'])
def test_parse_errors(text):
    from solartrack_bag.errors import MsgDefinitionError
    with pytest.raises(MsgDefinitionError):
        parse_msg(text, 'demo_msgs/msg/Bad')


def test_normalize_type_name():
    assert normalize_type_name('std_msgs/Header') == 'std_msgs/msg/Header'
    assert normalize_type_name('Time', 'builtin_interfaces') == 'builtin_interfaces/msg/Time'
    with pytest.raises(LookupError):
        normalize_type_name('Header')


def test_full_text_is_rosbag2s_concatenation():
    registry = MsgRegistry([SHARE])
    expected = (
        _file_text(SHARE, 'sensor_msgs/msg/JointState')
        + '\n' + '=' * 80 + '\nMSG: std_msgs/Header\n'
        + _file_text(SHARE, 'std_msgs/msg/Header')
        + '\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\n'
        + _file_text(SHARE, 'builtin_interfaces/msg/Time'))
    assert registry.full_text('sensor_msgs/msg/JointState') == expected


def test_full_text_orders_dependencies_depth_first_and_sorted():
    registry = MsgRegistry([SHARE])
    text = registry.full_text('diagnostic_msgs/msg/DiagnosticArray')
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    # DiagnosticArray.msg names 'DiagnosticStatus' (package relative) and 'std_msgs/Header';
    # the sorted names are visited depth first, each once.
    assert headers == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                       'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert text.count(DELIMITER) == 4


def test_our_messages_found_in_the_source_tree():
    registry = MsgRegistry([SOURCE])
    for name in OUR_TYPES:
        path = registry.find_file(f'solartrack_msgs/msg/{name}')
        assert path == SOURCE / 'solartrack_msgs' / 'msg' / f'{name}.msg'
    text = MsgRegistry([SOURCE, SHARE]).full_text('solartrack_msgs/msg/ControllerState')
    assert text.startswith(_file_text(SOURCE, 'solartrack_msgs/msg/ControllerState'))
    assert 'MSG: std_msgs/Header\n' in text


def test_default_search_paths_find_everything():
    registry = MsgRegistry()
    for name in OUR_TYPES:
        registry.closure(f'solartrack_msgs/msg/{name}')
    registry.closure('diagnostic_msgs/msg/DiagnosticArray')


def test_installed_solartrack_msgs_agree_with_the_source():
    installed = [root for root in MsgRegistry().search_paths
                 if (root / 'solartrack_msgs' / 'msg').is_dir() and root != SOURCE]
    if not installed:
        pytest.skip('solartrack_msgs is not installed (built) yet')
    for name in OUR_TYPES:
        msgtype = f'solartrack_msgs/msg/{name}'
        assert _file_text(installed[0], msgtype) == _file_text(SOURCE, msgtype)
        if installed_rihs01(msgtype, installed) is not None:
            assert rihs01(MsgRegistry([SOURCE, SHARE]), msgtype) == installed_rihs01(
                msgtype, installed)


def test_missing_definition_names_the_roots(tmp_path):
    registry = MsgRegistry([tmp_path])
    with pytest.raises(LookupError, match=str(tmp_path)):
        registry.get('nope_msgs/msg/Nothing')


def test_split_schema_text_round_trip():
    registry = MsgRegistry([SHARE])
    text = registry.full_text('diagnostic_msgs/msg/DiagnosticArray')
    parts = split_schema_text(text, 'diagnostic_msgs/msg/DiagnosticArray')
    assert list(parts) == ['diagnostic_msgs/msg/DiagnosticArray',
                           'diagnostic_msgs/msg/DiagnosticStatus', 'diagnostic_msgs/msg/KeyValue',
                           'std_msgs/msg/Header', 'builtin_interfaces/msg/Time']
    from_schema = MsgRegistry([])
    from_schema.add_schema('diagnostic_msgs/msg/DiagnosticArray', text)
    for name in parts:
        assert from_schema.get(name).fields == registry.get(name).fields


def _installed_types():
    return sorted(f'{path.parent.parent.name}/msg/{path.stem}'
                  for path in SHARE.glob('*/msg/*.msg') if path.with_suffix('.json').is_file())


def test_type_hashes_match_rosidl_for_every_installed_message():
    registry = MsgRegistry([SHARE])
    types = _installed_types()
    assert len(types) > 50
    mismatched = [msgtype for msgtype in types
                  if rihs01(registry, msgtype) != installed_rihs01(msgtype, [SHARE])]
    assert not mismatched


def test_type_hash_known_value():
    # From share/sensor_msgs/msg/JointState.json of ros-jazzy-sensor-msgs.
    content = json.loads((SHARE / 'sensor_msgs' / 'msg' / 'JointState.json').read_text())
    assert content['type_hashes'][0]['type_name'] == 'sensor_msgs/msg/JointState'
    assert rihs01(MsgRegistry([SHARE]), 'sensor_msgs/msg/JointState') == (
        content['type_hashes'][0]['hash_string'])


def test_our_type_hashes_match_rosbags(typestore):
    registry = MsgRegistry([SOURCE, SHARE])
    for name in OUR_TYPES:
        msgtype = f'solartrack_msgs/msg/{name}'
        assert rihs01(registry, msgtype) == typestore.hash_rihs01(msgtype)


def test_rosbags_hash_differs_from_rosidl_only_on_char_fields_and_ours_does_not(typestore):
    """Why typehash.py is ours: rosbags' RIHS01 is rosidl's except for types with char."""
    from rosbags.typesys import get_types_from_msg
    registry = MsgRegistry([SHARE])
    differ = []
    for msgtype in _installed_types():
        installed = installed_rihs01(msgtype, [SHARE])
        assert rihs01(registry, msgtype) == installed, msgtype
        types = {}
        for name, definition in registry.closure(msgtype).items():
            types.update(get_types_from_msg(definition.text, name))
        store = type(typestore)()
        store.register(types)
        if store.hash_rihs01(msgtype) != installed:
            differ.append(msgtype)
    with_char = [m for m in differ if any(
        re.search(r'^\s*char\b', d.text, re.M) for d in registry.closure(m).values())]
    assert differ and differ == with_char, differ
