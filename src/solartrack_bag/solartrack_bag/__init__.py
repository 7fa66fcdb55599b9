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
"""

from solartrack_bag.batch import encode_batch, stamp_fields
from solartrack_bag.cdr import decode_message, encode_message
from solartrack_bag.encoders import (
    encode_controller_state,
    encode_diagnostic_array,
    encode_energy,
    encode_float64_multi_array,
    encode_joint_state,
    encode_sun_reference,
    encode_tracking_metrics,
)
from solartrack_bag.errors import (
    BagClosedError,
    BagDataWarning,
    BagError,
    BagExistsError,
    BagFormatError,
    BagNotFoundError,
    BagTopicError,
    BagTruncatedWarning,
    BagValueError,
    CdrError,
    MsgDefinitionError,
)
from solartrack_bag.metadata import BagMetadata, parse_metadata, TopicInfo
from solartrack_bag.msgdef import default_registry, default_search_paths, MsgRegistry
from solartrack_bag.qos import QOS_DEFAULT, QOS_LATCHED, QOS_SENSOR_DATA, QosProfile
from solartrack_bag.reader import (
    bag_info,
    BagInfo,
    find_bags,
    is_bag,
    read_bag,
    read_run_metadata,
    TopicData,
)
from solartrack_bag.recover import recover_bag
from solartrack_bag.typehash import rihs01
from solartrack_bag.version import __version__
from solartrack_bag.writer import BagWriter, DEFAULT_CHUNK_SIZE, RUN_METADATA_NAME

__all__ = [
    'BagClosedError', 'BagDataWarning', 'BagError', 'BagExistsError', 'BagFormatError',
    'BagInfo', 'BagMetadata', 'BagNotFoundError', 'BagTopicError', 'BagTruncatedWarning',
    'BagValueError', 'BagWriter', 'CdrError', 'DEFAULT_CHUNK_SIZE', 'MsgDefinitionError',
    'MsgRegistry', 'QOS_DEFAULT', 'QOS_LATCHED', 'QOS_SENSOR_DATA', 'QosProfile',
    'RUN_METADATA_NAME', 'TopicData', 'TopicInfo', '__version__', 'bag_info', 'decode_message',
    'default_registry', 'default_search_paths', 'encode_batch', 'encode_controller_state',
    'encode_diagnostic_array', 'encode_energy', 'encode_float64_multi_array',
    'encode_joint_state', 'encode_message', 'encode_sun_reference', 'encode_tracking_metrics',
    'find_bags', 'is_bag',
    'parse_metadata', 'read_bag', 'read_run_metadata', 'recover_bag', 'rihs01', 'stamp_fields',
]
