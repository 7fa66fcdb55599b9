"""
Recover a bag left by a killed run into a complete one that ``ros2 bag play`` accepts.

A run killed midway leaves an MCAP file without summary and footer, and no ``metadata.yaml``.
:func:`recover_bag` copies every readable message (every complete chunk) with its schema, QoS
and type hash into a new bag directory written by :class:`~solartrack_bag.BagWriter`. The
original is left untouched.
"""

from pathlib import Path

import numpy as np
from solartrack_bag.errors import BagFormatError
from solartrack_bag.qos import parse_qos_profiles, QOS_DEFAULT
from solartrack_bag.reader import _Bag, _run_metadata, bag_info
from solartrack_bag.writer import BagWriter


def _payloads(bag, topic):
    """Return log times, publish times and payload bytes of a topic, in file order."""
    logs, publishes, payloads = [], [], []
    for scan, channel_id in bag.topics[topic]:
        for segment in scan.segments.get(channel_id, ()):
            payloads.extend(segment.payload(index) for index in range(len(segment.log_t_ns)))
            logs.append(segment.log_t_ns)
            publishes.append(segment.publish_t_ns)
    if not logs:
        return np.empty(0, np.int64), np.empty(0, np.int64), []
    return np.concatenate(logs), np.concatenate(publishes), payloads


def recover_bag(path, output=None, **writer_kwargs):
    """
    Copy what is readable of a (possibly truncated) bag into a new, complete bag.

    Parameters
    ----------
    path : path-like
        Bag directory or ``.mcap`` file.
    output : path-like, optional
        New bag directory. Default: ``<path>_recovered`` beside the input.
    **writer_kwargs
        Passed to :class:`~solartrack_bag.BagWriter` (compression, chunk size...).

    Returns
    -------
    BagInfo
        Description of the new bag.

    Warns
    -----
    BagTruncatedWarning
        If the input is truncated (that is why one recovers it).

    """
    source = Path(path)
    output = Path(output) if output is not None else source.with_name(
        source.name.removesuffix('.mcap') + '_recovered')
    bag = _Bag(source, None)
    run_metadata = _run_metadata(bag.scans, bag.metadata)
    with BagWriter(output, run_metadata=run_metadata, **writer_kwargs) as writer:
        writer.write_interleaved(copy_topics(bag, writer))
    return bag_info(output)


def copy_topics(bag, writer):
    """
    Declare every topic of a read bag in a writer; return its messages as write batches.

    Parameters
    ----------
    bag : solartrack_bag.reader._Bag
        The opened source.
    writer : BagWriter
        The destination: each topic is added with its schema text, QoS and type hash.

    Returns
    -------
    dict
        Topic -> ``(log_t_ns, payloads, publish_t_ns)`` for :meth:`BagWriter.write_interleaved`.

    """
    batches = {}
    for topic in sorted(bag.topics):
        scan, channel_id = bag.topics[topic][0]
        channel = scan.channels[channel_id]
        schema = scan.schemas.get(channel.schema_id)
        try:
            qos = parse_qos_profiles(channel.metadata.get('offered_qos_profiles', ''))
        except BagFormatError:
            qos = []
        definition = None
        if schema is not None and schema.encoding == 'ros2msg' and schema.data:
            definition = schema.data.decode('utf-8')
        writer.add_topic(topic, bag.msgtype(topic), qos or QOS_DEFAULT,
                         definition=definition,
                         type_hash=channel.metadata.get('topic_type_hash') or None)
        log, publish, payloads = _payloads(bag, topic)
        if payloads:
            batches[topic] = (log, payloads, publish)
    return batches
