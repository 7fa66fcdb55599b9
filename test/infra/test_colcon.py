"""
Build a clean copy of src/ with colcon (from PyPI) as a user with ROS 2 Jazzy would.

Then check the install tree: ament index markers, share/<pkg>/package.xml, every console script
where ``ros2 run`` looks for it, and the messages importable after sourcing
``install/setup.bash``.
"""

import configparser
import glob
import os
import shutil
import subprocess
import sys

import pytest

PYTHON_PACKAGES = ('solartrack_bag', 'solartrack_bringup', 'solartrack_cli',
                   'solartrack_control', 'solartrack_core', 'solartrack_engine',
                   'solartrack_ephemeris', 'solartrack_node', 'solartrack_report',
                   'solartrack_sim', 'solartrack_studies', 'solartrack_supervisor',
                   'solartrack_tools')
ALL_PACKAGES = PYTHON_PACKAGES + ('solartrack_msgs',)
IGNORED = shutil.ignore_patterns('__pycache__', '*.egg-info', '*.pyc', 'build', 'install', 'log')
# Every package's executables, as its setup.py lists them (explicit entry points).
EXECUTABLES = {
    'solartrack_bag': ['player', 'recorder'],
    'solartrack_control': ['controller'],
    'solartrack_ephemeris': ['sun_reference'],
    'solartrack_sim': ['plant', 'stm32_bridge'],
    'solartrack_cli': ['solartrack'],
    'solartrack_engine': ['metrics'],
    'solartrack_supervisor': ['supervisor'],
}

# One worker builds the workspace once (the fixture is module-scoped; under xdist's load
# distribution two workers each built it: 283 + 216 s in CI). run_tests.sh: --dist loadgroup.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group('colcon')]


def clean_env(**extra):
    """Return the environment of a shell in which only the venv is 'sourced'."""
    env = {key: value for key, value in os.environ.items()
           if key not in ('PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH',
                          'CMAKE_PREFIX_PATH', 'COLCON_PREFIX_PATH',
                          '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + env.get('PATH', '')
    env.update(extra)
    return env


@pytest.fixture(scope='module')
def workspace(repo_root, tmp_path_factory):
    """Copy src/ into an empty directory and run ``colcon build --base-paths src`` there."""
    root = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(os.path.join(repo_root, 'src'), root / 'src', ignore=IGNORED)
    env = clean_env(AMENT_PREFIX_PATH=sys.prefix, CMAKE_PREFIX_PATH=sys.prefix)
    result = subprocess.run(
        [os.path.join(os.path.dirname(sys.executable), 'colcon'), 'build', '--base-paths', 'src',
         '--parallel-workers', str(os.cpu_count() or 2)],
        cwd=root, env=env, capture_output=True, text=True, timeout=600)
    if result.returncode != 0:
        logs = sorted(glob.glob(str(root / 'log' / 'latest_build' / '*' / 'stdout_stderr.log')))
        tails = ''.join(f'\n--- {p}\n' + open(p, encoding='utf-8').read()[-3000:] for p in logs)
        pytest.fail(f'colcon build failed:\n{result.stdout[-3000:]}{result.stderr[-3000:]}'
                    f'{tails}')
    return root


def installed_console_scripts(install, package):
    pattern = os.path.join(install, package, 'lib', 'python3.*', 'site-packages',
                           f'{package}-*.egg-info', 'entry_points.txt')
    paths = glob.glob(pattern)
    if not paths:
        return []
    entry_points = configparser.ConfigParser()
    entry_points.read(paths[0])
    if not entry_points.has_section('console_scripts'):
        return []
    return sorted(entry_points.options('console_scripts'))


def test_colcon_builds_every_package(workspace):
    installed = sorted(os.listdir(workspace / 'install'))
    assert set(ALL_PACKAGES) <= set(installed)


@pytest.mark.parametrize('package', ALL_PACKAGES)
def test_install_tree_has_the_ament_index_marker_and_the_manifest(workspace, repo_root, package):
    prefix = workspace / 'install' / package
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    assert marker.is_file()
    with open(prefix / 'share' / package / 'package.xml', 'rb') as installed, open(
            os.path.join(repo_root, 'src', package, 'package.xml'), 'rb') as source:
        assert installed.read() == source.read()


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_console_script_is_where_ros2_run_looks(workspace, ros2run_resolve, package):
    install = workspace / 'install'
    prefixes = os.pathsep.join(str(install / p) for p in ALL_PACKAGES)
    for exe in installed_console_scripts(install, package):
        path = ros2run_resolve(package, exe, prefixes)
        assert path == str(install / package / 'lib' / package / exe)
    if package == 'solartrack_cli':
        assert 'solartrack' in installed_console_scripts(install, package)


def test_messages_import_from_the_install_tree_after_sourcing_setup_bash(workspace):
    script = ('source install/setup.bash && python -c "import solartrack_msgs.msg as m; '
              'from solartrack_msgs.msg import ControllerState, Energy, SunReference, '
              'TrackingMetrics; print(m.__file__); SunReference(azimuth_rad=1.0)"')
    result = subprocess.run(['bash', '-c', script], cwd=workspace, env=clean_env(),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().startswith(str(workspace / 'install' / 'solartrack_msgs'))


def test_umbrella_runs_from_the_install_tree(workspace):
    exe = 'install/solartrack_cli/lib/solartrack_cli/solartrack'
    script = f'source install/setup.bash && {exe} --version && python -c ' \
             '"import solartrack_cli.cli as c; print(c.__file__)"'
    result = subprocess.run(['bash', '-c', script], cwd=workspace, env=clean_env(),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    version, module = result.stdout.strip().splitlines()
    assert version.startswith('solartrack ')
    assert module.startswith(str(workspace / 'install' / 'solartrack_cli'))


def test_the_old_umbrella_name_runs_the_new_one_from_the_install_tree(workspace):
    """Colcon's own layout (a prefix per package): the deprecated name finds the new one."""
    for exe in ('metrics', 'supervisor', 'solartrack'):
        path = workspace / 'install' / 'solartrack_tools' / 'lib' / 'solartrack_tools' / exe
        assert os.access(path, os.X_OK), path
    script = ('source install/setup.bash && '
              'install/solartrack_tools/lib/solartrack_tools/solartrack --version')
    result = subprocess.run(['bash', '-c', script], cwd=workspace, env=clean_env(),
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('solartrack ')
    assert 'solartrack_tools solartrack is deprecated' in result.stderr


def test_every_executable_is_installed_and_the_launch_files_are_shared(workspace):
    install = workspace / 'install'
    for package in PYTHON_PACKAGES:
        assert installed_console_scripts(install, package) == EXECUTABLES.get(package, [])
    share = install / 'solartrack_bringup' / 'share' / 'solartrack_bringup'
    assert sorted(os.listdir(share / 'launch')) == sorted(
        os.listdir(workspace / 'src' / 'solartrack_bringup' / 'launch'))
    assert (share / 'config' / 'graph.yaml').is_file()


def test_a_node_starts_from_the_install_tree(workspace):
    exe = 'install/solartrack_control/lib/solartrack_control/controller'
    script = f'source install/setup.bash && {exe} --ros-args -p algorithm:=mpc'
    result = subprocess.run(['bash', '-c', script], cwd=workspace, env=clean_env(
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID='9'), capture_output=True,
        text=True, timeout=120)
    # The node imported everything it needs from the install tree and refused the parameter.
    assert result.returncode == 2, result.stderr
    assert 'algorithm' in result.stderr and 'mpc' in result.stderr
