"""
The Fast DDS profile of the graph's processes: announcements every 0.5 s, heartbeats every 0.1 s.

Fast DDS announces a participant every 3 s by default, so a node that joins late can wait
about 3 s to discover its peers (shared/ROS2-NOTES.md: a 0.5 s ``leaseAnnouncement`` cuts it
to under 0.7 s). Measured with ``solartrack up`` (5 s lockstep run): without the profile the
controller received the latched reference trajectory 2.2-2.9 s after it subscribed, with it
0.05 s.

A reliable writer learns that its readers have a sample from their acknowledgements, which
they send when the writer's heartbeat asks; Fast DDS's default heartbeat period is 3 s. A
node that finishes waits for its last messages to be acknowledged (``wait_for_all_acked``):
measured, the lockstep plant of a 2 s run logged "finished" 2.1 s after the metrics node had
all its samples, and with a 0.1 s heartbeat 0.09 s after. So every writer's heartbeat period
is 0.1 s (the default data_writer profile below).

Only these two periods change. The discovery range stays what
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says (loopback here): rmw_fastrtps applies it on top of the
profile. Every solartrack process takes it just before ``rclpy.init`` (solartrack_node.spin,
the container, the monitor of ``solartrack up``; :func:`use_in_process`), so nodes started by
``ros2 run``, ``ros2 launch`` or ``solartrack up`` all have it, unless the user has chosen a
profile (``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE`` set). The test
suite writes the same text (test/conftest.py).
"""

import os
from pathlib import Path
import tempfile

#: The variables through which Fast DDS takes a default profile file.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')

#: The profile: the default participant with a 0.5 s lease announcement.
PROFILE_XML = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="solartrack_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="solartrack_data_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def write_profile(path):
    """
    Write the profile to a file, atomically (processes starting together share one file).

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    pathlib.Path
        ``path``.

    """
    path = Path(path)
    fd, temporary = tempfile.mkstemp(prefix='.fastdds-', dir=path.parent)
    with os.fdopen(fd, 'w', encoding='utf-8') as stream:
        stream.write(PROFILE_XML)
    os.replace(temporary, path)
    return path


def user_profile(environ=os.environ):
    """Return the profile file the user chose, or None."""
    for name in PROFILE_VARIABLES:
        if environ.get(name):
            return environ[name]
    return None


def use_in_process(environ=os.environ, directory=None):
    """
    Give this process (and its children) the profile, unless the user has chosen one.

    Call before ``rclpy.init``: Fast DDS reads the variable when it makes the participant.

    Parameters
    ----------
    environ : mapping
        The environment to read and set (a test passes a dict).
    directory : path-like, optional
        Where to write ``solartrack-fastdds.xml`` (default: the temporary directory).

    Returns
    -------
    str
        The profile file in use (the user's or this one).

    """
    chosen = user_profile(environ)
    if chosen:
        return chosen
    path = Path(directory or tempfile.gettempdir()) / f'solartrack-fastdds-{os.getuid()}.xml'
    write_profile(path)
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)
