"""
rosbag2-compatible MCAP bags for solartrack, without rosbag2 or rclpy.

- :class:`BagWriter` writes a bag directory (``metadata.yaml`` version 9 + one MCAP file with
  the ``ros2`` profile), fast enough for the offline engine (:meth:`BagWriter.write_many`).
- :func:`read_bag` reads bags written here or by ``ros2 bag record`` into numpy arrays.
- ``encode_*`` build CDR messages of the project's topics from arrays; :func:`encode_message`
  and :func:`decode_message` handle any type from its ``.msg`` definition.

The MCAP container is written and read by foxglove's ``mcap`` library; the package imports
only the standard library, numpy, mcap, zstandard and PyYAML (lz4 when a bag uses lz4 chunks):
no ROS.

The names below are loaded on first use (PEP 562): a node that needs one module (the topic
names, the wire codecs) does not pay for the MCAP reader and writer (10 MB resident).
"""

import importlib

#: Each exported name and the submodule that defines it.
_EXPORTS = {
    'encode_batch': 'batch', 'stamp_fields': 'batch',
    'decode_message': 'cdr', 'encode_message': 'cdr',
    'encode_controller_state': 'encoders', 'encode_diagnostic_array': 'encoders',
    'encode_energy': 'encoders', 'encode_float64_multi_array': 'encoders',
    'encode_joint_state': 'encoders', 'encode_sun_reference': 'encoders',
    'encode_tracking_metrics': 'encoders',
    'BagClosedError': 'errors', 'BagDataWarning': 'errors', 'BagError': 'errors',
    'BagExistsError': 'errors', 'BagFormatError': 'errors', 'BagNotFoundError': 'errors',
    'BagTopicError': 'errors', 'BagTruncatedWarning': 'errors', 'BagValueError': 'errors',
    'CdrError': 'errors', 'MsgDefinitionError': 'errors',
    'BagMetadata': 'metadata', 'parse_metadata': 'metadata', 'TopicInfo': 'metadata',
    'default_registry': 'msgdef', 'default_search_paths': 'msgdef', 'MsgRegistry': 'msgdef',
    'QOS_DEFAULT': 'qos', 'QOS_LATCHED': 'qos', 'QOS_SENSOR_DATA': 'qos', 'QosProfile': 'qos',
    'bag_info': 'reader', 'BagInfo': 'reader', 'find_bags': 'reader', 'is_bag': 'reader',
    'read_bag': 'reader', 'read_run_metadata': 'reader', 'TopicData': 'reader',
    'recover_bag': 'recover',
    'rihs01': 'typehash',
    '__version__': 'version',
    'BagWriter': 'writer', 'DEFAULT_CHUNK_SIZE': 'writer', 'RUN_METADATA_NAME': 'writer',
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    """Load an exported name from its submodule on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{module}'), name)
    globals()[name] = value
    return value


def __dir__():
    """List the exported names with the loaded ones."""
    return sorted(set(globals()) | set(_EXPORTS))
