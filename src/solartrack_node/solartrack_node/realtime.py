"""
Real-time scheduling of a loop node as ros2_control_node offers it: mlock, SCHED_FIFO, a CPU.

The plant, the STM32 bridge and the controller declare three parameters (all off by default,
all read only):

- ``realtime.lock_memory`` (bool): ``mlockall(MCL_CURRENT | MCL_FUTURE)``, so that no page of
  the process is swapped or paged in during a tick;
- ``realtime.priority`` (int, 0 = the normal scheduler): run the loop thread (the thread that
  spins the node's executor) at this SCHED_FIFO priority, 1-99. ros2_control_node uses 50;
  on a PREEMPT_RT kernel the threaded interrupt handlers run at 50, and a loop above them can
  starve them;
- ``realtime.cpu`` (int, -1 = any): pin the loop thread to this CPU.

solartrack_node.spin applies them in the loop thread after the node is made, before its first
spin (a container: the highest priority and CPU any of its nodes asks). Only that thread
changes: the DDS threads that rmw_fastrtps made when the node was created keep the normal
scheduler (as the ROS 2 real-time guide advises), and threads made later inherit the loop
thread's policy. A setting the process is not permitted (no
CAP_SYS_NICE and ``ulimit -r`` 0, a locked-memory limit too small, a CPU outside the process's
affinity) is refused: the node stops before its first spin with one line that names the
parameter, its value and the reason (exit status 2, as for any bad parameter). A loop that
asked for real time and silently ran without it would be measured wrong.

Measured in benchmarks/bench_graph.py (the realtime graph with and without, in one run):
docs/graph.md, "Real-time scheduling".
"""

import ctypes
import ctypes.util
import errno
import os
import resource

from solartrack_node.params import Param, ParameterError

#: The parameters a loop node declares (with the node's other parameters).
PARAMS = [
    Param('realtime.lock_memory', False, 'Lock all of the process memory (mlockall), as '
          "ros2_control_node's lock_memory.", read_only=True),
    Param('realtime.priority', 0, 'SCHED_FIFO priority of the loop thread, 1-99; 0 keeps the '
          'normal scheduler.', read_only=True, low=0, high=99),
    Param('realtime.cpu', -1, 'CPU the loop thread is pinned to; -1 for any.', read_only=True,
          low=-1, high=1023),
]

MCL_CURRENT = 1
MCL_FUTURE = 2


class System:
    """The system calls :func:`apply` makes (a test replaces them)."""

    def mlockall(self):
        """Lock current and future pages; raise OSError on failure."""
        libc = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            code = ctypes.get_errno()
            raise OSError(code, os.strerror(code))

    def set_fifo(self, priority):
        """Put the calling thread on SCHED_FIFO at a priority."""
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))

    def pin(self, cpu):
        """Pin the calling thread to one CPU."""
        os.sched_setaffinity(0, {cpu})

    def allowed_cpus(self):
        """Return the CPUs this process may run on."""
        return os.sched_getaffinity(0)

    def rtprio_limit(self):
        """Return the soft RLIMIT_RTPRIO."""
        return resource.getrlimit(resource.RLIMIT_RTPRIO)[0]

    def memlock_limit_kb(self):
        """Return the soft RLIMIT_MEMLOCK in kB (None if unlimited)."""
        soft = resource.getrlimit(resource.RLIMIT_MEMLOCK)[0]
        return None if soft == resource.RLIM_INFINITY else soft // 1024


def requested(values):
    """Return whether any real-time option is on in a node's parameter values."""
    return bool(values.get('realtime.lock_memory') or values.get('realtime.priority', 0) > 0
                or values.get('realtime.cpu', -1) >= 0)


def apply(values, system=None):
    """
    Apply a loop node's real-time options to the calling thread and the process.

    Parameters
    ----------
    values : mapping
        The node's parameter values (the ``realtime.*`` keys of :data:`PARAMS`).
    system : System, optional
        The system calls (a test hook).

    Returns
    -------
    str
        What was applied, for the node's log ('' when nothing was asked).

    Raises
    ------
    ParameterError
        One line naming the parameter, its value and why it is not permitted.

    """
    system = system or System()
    done = []
    cpu = int(values.get('realtime.cpu', -1))
    if cpu >= 0:
        allowed = sorted(system.allowed_cpus())
        if cpu not in allowed:
            raise ParameterError(f'parameter realtime.cpu={cpu}: this process may run on CPUs '
                                 f'{allowed} only')
        try:
            system.pin(cpu)
        except OSError as error:
            raise ParameterError(f'parameter realtime.cpu={cpu}: sched_setaffinity failed '
                                 f'({errno.errorcode.get(error.errno, error.errno)}: '
                                 f'{error.strerror})') from None
        done.append(f'pinned to CPU {cpu}')
    if values.get('realtime.lock_memory'):
        try:
            system.mlockall()
        except OSError as error:
            limit = system.memlock_limit_kb()
            why = ('the locked-memory limit (ulimit -l) is '
                   + ('unlimited' if limit is None else f'{limit} kB')
                   + '; raise it, or give the process CAP_IPC_LOCK')
            raise ParameterError(f'parameter realtime.lock_memory=true: mlockall failed '
                                 f'({errno.errorcode.get(error.errno, error.errno)}: '
                                 f'{error.strerror}); {why}') from None
        done.append('memory locked')
    priority = int(values.get('realtime.priority', 0))
    if priority > 0:
        try:
            system.set_fifo(priority)
        except PermissionError:
            raise ParameterError(
                f'parameter realtime.priority={priority}: SCHED_FIFO is not permitted for this '
                f'process (the real-time priority limit, ulimit -r, is '
                f'{system.rtprio_limit()}; allow it in /etc/security/limits.conf, e.g. '
                f'"@realtime - rtprio 99", or give the process CAP_SYS_NICE)') from None
        except OSError as error:
            raise ParameterError(f'parameter realtime.priority={priority}: sched_setscheduler '
                                 f'failed ({errno.errorcode.get(error.errno, error.errno)}: '
                                 f'{error.strerror})') from None
        done.append(f'SCHED_FIFO priority {priority}')
    return ', '.join(done)
