"""
Provide the fixtures shared by every test area of the workspace.

ROS 2 fixtures keep DDS on the loopback interface and give every test a ROS_DOMAIN_ID of its
own:

- ``ros_domain_id``: a domain id from ``ros_domain_range`` that no other test holds, in this
  pytest process or in any other one on the machine (an exclusive lock file per id);
- ``ros_env``: a copy of ``os.environ`` for subprocesses with that id,
  ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``ROS_PYTHON_CHECK_FIELDS=1``, a private log
  directory and a Fast DDS profile with a 0.5 s participant announcement period (a late joiner
  is discovered in well under a second instead of ~3 s);
- ``rclpy_context``: an initialised :class:`rclpy.context.Context` in the test process, with
  the same settings.

Each area may override ``ros_domain_range`` in its own conftest.py to use the ids assigned to
it. The default range, 11-40, belongs to test/infra and test/graph (10 is the
default ROS_DOMAIN_ID that scripts/run_tests.sh and .ci/run export for anything else).

Property tests (hypothesis) run under the ``solartrack`` profile: derandomized, so every run of
the suite draws the same examples and a failure is reproduced by running it again, never by
luck. ``pytest --hypothesis-profile=explore`` draws fresh random examples to search for new
failures; a failure found that way becomes an ``@example`` in its test.
"""

import fcntl
import importlib.util
import os
import sys
import tempfile

from hypothesis import HealthCheck, settings
import pytest

# The Fast DDS participant profile every solartrack process takes (solartrack_node.dds); the
# fixtures write it once per session and give it explicitly.
from solartrack_node.dds import PROFILE_XML as FASTDDS_PROFILE


def _load_skip_policy():
    """Import test/skip_policy.py by path (the suite runs with --import-mode=importlib)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'skip_policy.py')
    spec = importlib.util.spec_from_file_location('solartrack_skip_policy', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def pytest_configure(config):
    """Register the skip policy: every skip reason listed, unlisted ones fail a strict run."""
    config.pluginmanager.register(_load_skip_policy().SkipPolicy(), 'solartrack_skip_policy')


settings.register_profile('solartrack', derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile('explore', deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile('solartrack')

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_DOMAIN_RANGE = range(11, 41)


# Variables that could widen discovery or point ROS at another installation.
_UNSAFE_ROS_VARIABLES = (
    'ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS', 'ROS_DISCOVERY_SERVER', 'ROS_SUPER_CLIENT',
    'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
    'RMW_FASTRTPS_USE_QOS_FROM_XML', 'CYCLONEDDS_URI',
)

_next_domain_index = [0]


@pytest.fixture(scope='session')
def repo_root():
    """Return the absolute path of the workspace checkout."""
    return REPO_ROOT


@pytest.fixture(scope='session')
def ros_domain_range():
    """
    Return the ROS_DOMAIN_IDs this test area may use.

    Override this fixture in an area's conftest.py to use the ids assigned to that area.
    """
    return DEFAULT_DOMAIN_RANGE


@pytest.fixture
def ros_domain_id(ros_domain_range):
    """
    Hold a ROS_DOMAIN_ID that no other test uses while this one runs.

    The id is locked with ``flock`` on ``<tmp>/solartrack-ros-domain-<id>.lock``, so concurrent
    pytest processes (two checkouts, two engineers) never share one either. Ids are handed out
    round-robin, so consecutive tests in one process do not reuse the same id.
    """
    ids = list(ros_domain_range)
    if not ids:
        pytest.fail('ros_domain_range is empty')
    lock_dir = tempfile.gettempdir()
    start = _next_domain_index[0]
    for offset in range(len(ids)):
        domain_id = ids[(start + offset) % len(ids)]
        path = os.path.join(lock_dir, f'solartrack-ros-domain-{domain_id}.lock')
        handle = open(path, 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        _next_domain_index[0] = (start + offset + 1) % len(ids)
        try:
            yield domain_id
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    pytest.fail(f'no free ROS_DOMAIN_ID in {ids[0]}..{ids[-1]}: all locked by other tests')


@pytest.fixture(scope='session')
def fastdds_profile(tmp_path_factory):
    """Write the Fast DDS test profile once per session and return its path."""
    path = tmp_path_factory.mktemp('fastdds') / 'solartrack_test_profile.xml'
    path.write_text(FASTDDS_PROFILE, encoding='utf-8')
    return str(path)


def ros_environment(domain_id, log_dir, profile, base=None):
    """
    Build a loopback-only ROS 2 environment.

    Parameters
    ----------
    domain_id : int
        The ROS_DOMAIN_ID.
    log_dir : str
        Directory for ROS logs (ROS_LOG_DIR).
    profile : str
        Path of the Fast DDS XML profile.
    base : dict, optional
        Environment to start from; ``os.environ`` when None.

    Returns
    -------
    dict
        The environment.

    """
    env = dict(os.environ if base is None else base)
    for name in _UNSAFE_ROS_VARIABLES:
        env.pop(name, None)
    env.update({
        'ROS_DOMAIN_ID': str(domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_PYTHON_CHECK_FIELDS': '1',
        'ROS_LOG_DIR': str(log_dir),
        'RCUTILS_COLORIZED_OUTPUT': '0',
        'PYTHONUNBUFFERED': '1',
        'FASTRTPS_DEFAULT_PROFILES_FILE': profile,
    })
    return env


@pytest.fixture
def ros_env(ros_domain_id, fastdds_profile, tmp_path):
    """Return an environment for ROS 2 subprocesses of this test (see the module docstring)."""
    log_dir = tmp_path / 'ros_log'
    log_dir.mkdir(exist_ok=True)
    return ros_environment(ros_domain_id, log_dir, fastdds_profile)


@pytest.fixture
def rclpy_context(ros_domain_id, fastdds_profile, tmp_path, monkeypatch):
    """
    Initialise rclpy in this process with a private domain and loopback-only discovery.

    Yields
    ------
    rclpy.context.Context
        The initialised context; shut down after the test.

    """
    rclpy = pytest.importorskip('rclpy')
    log_dir = tmp_path / 'ros_log'
    log_dir.mkdir(exist_ok=True)
    for name, value in ros_environment(ros_domain_id, log_dir, fastdds_profile, base={}).items():
        monkeypatch.setenv(name, value)
    for name in _UNSAFE_ROS_VARIABLES:
        if name != 'FASTRTPS_DEFAULT_PROFILES_FILE':
            monkeypatch.delenv(name, raising=False)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture(scope='session')
def venv_python():
    """Return the interpreter running the tests (the workspace venv's python)."""
    return sys.executable


@pytest.fixture(scope='session')
def msg_samples():
    """
    Load test/graph/msg_samples.py: a filled sample of every solartrack_msgs message.

    Returns
    -------
    module
        The module (``SAMPLES``, ``TYPE_NAMES``, ``build()``, ``differences()``).

    """
    path = os.path.join(REPO_ROOT, 'test', 'graph', 'msg_samples.py')
    spec = importlib.util.spec_from_file_location('solartrack_test_msg_samples', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def resolve_ros2_executable(package, executable, ament_prefix_path):
    """
    Find an executable the way ``ros2 run <package> <executable>`` does.

    ros2run asks the ament index for the package's prefix (the first entry of AMENT_PREFIX_PATH
    holding ``share/ament_index/resource_index/packages/<package>``), walks
    ``<prefix>/lib/<package>/`` (skipping directories whose name starts with a dot) for
    executable files, and requires exactly one whose name is ``executable``.

    Parameters
    ----------
    package : str
        The package name.
    executable : str
        The executable name.
    ament_prefix_path : str
        The AMENT_PREFIX_PATH to search (``os.pathsep``-separated).

    Returns
    -------
    str
        The executable's path.

    Raises
    ------
    LookupError
        If the package is not in the index, or there is not exactly one such executable.

    """
    prefix = None
    for candidate in filter(None, ament_prefix_path.split(os.pathsep)):
        marker = os.path.join(candidate, 'share', 'ament_index', 'resource_index', 'packages',
                              package)
        if os.path.isfile(marker):
            prefix = candidate
            break
    if prefix is None:
        raise LookupError(f'package {package!r} not found in {ament_prefix_path!r}')
    matches = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, 'lib', package)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if filename == executable and os.access(path, os.X_OK):
                matches.append(path)
    if len(matches) != 1:
        raise LookupError(f'{len(matches)} executables {executable!r} in {prefix}/lib/{package}')
    return matches[0]


@pytest.fixture(scope='session')
def ros2run_resolve():
    """Return :func:`resolve_ros2_executable`, the ros2 run lookup."""
    return resolve_ros2_executable
