"""
What a recorder records and how it subscribes: the pure part of ``solartrack record``.

No ROS here (the recorder node, solartrack_bag.nodes.recorder, is the shell): which topics a
selection takes (a list, a regular expression, all; hidden topics only when asked), and the
QoS a subscription requests given the profiles the publishers offer, following
``ros2 bag record`` (rosbag2_transport ``Recorder::subscription_qos_for_topic``, Jazzy):

- reliable only if every publisher offers reliable, else best effort (a reliable reader does
  not match a best-effort writer);
- transient local only if every publisher offers it (a latched topic's last message is then
  received by a recorder started later), else volatile;
- history: keep all with reliable (rosbag2 uses keep last 10 by default; at 1 kHz a reader
  that falls 10 messages behind would lose messages that the publisher's keep-all history
  still held, and nothing lost is the point of the recorder; a best-effort link may lose
  messages on the wire anyway), keep last ``depth`` with best effort.
"""

from dataclasses import dataclass
import re
from typing import Optional, Tuple

from solartrack_bag.qos import QosProfile

#: Default depth of a best-effort subscription and of a transient-local one.
DEFAULT_DEPTH = 1000


def is_hidden(topic):
    """Return whether a topic is hidden (a name token starts with ``_``), as rcl defines it."""
    return any(token.startswith('_') for token in topic.split('/') if token)


@dataclass(frozen=True)
class Selection:
    """
    The topics a recorder takes.

    Attributes
    ----------
    topics : tuple of str
        Names to record (absolute).
    regex : str
        Also every topic whose full name matches this (``re.search``, as ``ros2 bag record -e``).
    exclude : str
        Never a topic whose name matches this (``--exclude-regex``).
    all_topics : bool
        Every topic (``-a``).
    include_hidden : bool
        Hidden topics too (``--include-hidden-topics``); an explicitly named one always.

    """

    topics: Tuple[str, ...] = ()
    regex: str = ''
    exclude: str = ''
    all_topics: bool = False
    include_hidden: bool = False

    def __post_init__(self):
        for name in self.topics:
            if not isinstance(name, str) or not name.startswith('/') or any(
                    c.isspace() for c in name):
                raise ValueError(f'topics: {name!r} is not an absolute topic name')
        for field in ('regex', 'exclude'):
            try:
                re.compile(getattr(self, field))
            except re.error as error:
                raise ValueError(f'{field}={getattr(self, field)!r}: not a regular expression '
                                 f'({error})') from None
        if not (self.topics or self.regex or self.all_topics):
            raise ValueError('nothing to record: name topics, a regex, or all topics')

    def wants(self, topic):
        """Return whether to record `topic`."""
        if self.exclude and re.search(self.exclude, topic):
            return False
        if topic in self.topics:
            return True
        if is_hidden(topic) and not self.include_hidden:
            return False
        if self.all_topics:
            return True
        return bool(self.regex) and re.search(self.regex, topic) is not None


@dataclass(frozen=True)
class SubscriptionQos:
    """The QoS a recorder's subscription requests (plain values; the node maps them)."""

    reliability: str     # 'reliable' or 'best_effort'
    durability: str      # 'volatile' or 'transient_local'
    history: str         # 'keep_all' or 'keep_last'
    depth: int


def subscription_qos(offered, default: Optional[QosProfile] = None):
    """
    Return the subscription QoS for a topic whose publishers offer `offered`.

    Parameters
    ----------
    offered : sequence of QosProfile
        The publishers' profiles (empty: none discovered yet; then `default` or reliable,
        volatile).
    default : QosProfile, optional
        Profile to assume when no publisher is known.

    Returns
    -------
    SubscriptionQos

    """
    profiles = list(offered) or ([default] if default is not None else [QosProfile()])
    reliable = all(p.reliability == 'reliable' for p in profiles)
    latched = all(p.durability == 'transient_local' for p in profiles)
    if reliable:
        return SubscriptionQos('reliable', 'transient_local' if latched else 'volatile',
                               'keep_all', DEFAULT_DEPTH)
    return SubscriptionQos('best_effort', 'transient_local' if latched else 'volatile',
                           'keep_last', DEFAULT_DEPTH)
