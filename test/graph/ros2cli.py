"""
Find ROS 2's own ``ros2`` command for the tests, or say why there is none.

A real ROS 2 install puts ``ros2`` on PATH; on these PyPI-only machines
``../shared/ros2-cli/install.sh`` installs Jazzy's unmodified ros2cli, launch and launch_ros
over the workspace venv. launch_ros imports composition_interfaces, which is not on PyPI; then
test/graph/shims goes on PYTHONPATH (see its docstring: the launch files use no composition).
"""

import importlib.util
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
INSTALLER = os.path.join(os.path.dirname(REPO), 'shared', 'ros2-cli', 'install.sh')


def find_ros2():
    """Return ``(path or None, reason)``."""
    on_path = shutil.which('ros2')
    if on_path:
        return on_path, 'ros2 on PATH'
    if not os.path.isfile(INSTALLER):
        return None, (f'no ros2 on PATH and no {INSTALLER} (a real ROS 2 install or '
                      '../shared/ros2-cli is needed)')
    result = subprocess.run(['bash', INSTALLER, sys.prefix], capture_output=True, text=True,
                            timeout=600)
    if result.returncode != 0:
        return None, f'{INSTALLER} failed: {result.stderr[-500:]}'
    return result.stdout.strip().splitlines()[-1], 'installed from ../shared/ros2-cli'


def environment(base):
    """Return ``base`` plus the composition_interfaces stand-in where it is missing."""
    env = dict(base)
    if importlib.util.find_spec('composition_interfaces') is None:
        shims = os.path.join(HERE, 'shims')
        env['PYTHONPATH'] = shims + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH')
                                     else '')
    return env
