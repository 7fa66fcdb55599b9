"""
Check that the venv is an ament prefix in which ``ros2 run`` finds every declared executable.

The set-up installs the Python packages in development mode (console scripts in
``<venv>/bin``) and links them into ``<venv>/lib/<package>/``, where ros2run looks.
"""

import importlib
import importlib.metadata
import os
import subprocess
import sys

from ament_index_python.packages import get_package_prefix, get_package_share_directory
import pytest

PYTHON_PACKAGES = ('solartrack_bag', 'solartrack_bringup', 'solartrack_cli',
                   'solartrack_control', 'solartrack_core', 'solartrack_engine',
                   'solartrack_ephemeris', 'solartrack_node', 'solartrack_report',
                   'solartrack_sim', 'solartrack_studies', 'solartrack_supervisor',
                   'solartrack_tools')


def console_scripts(package):
    return sorted(entry.name for entry in importlib.metadata.distribution(package).entry_points
                  if entry.group == 'console_scripts')


def test_ament_prefix_path_defaults_to_the_venv(venv_python, tmp_path):
    code = 'import os; print(os.environ["AMENT_PREFIX_PATH"])'
    result = subprocess.run([venv_python, '-c', code], capture_output=True, text=True,
                            env={'PATH': '/usr/bin:/bin'}, cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == sys.prefix


@pytest.mark.parametrize('package', PYTHON_PACKAGES + ('solartrack_msgs',))
def test_package_is_in_the_ament_index_of_the_venv(monkeypatch, repo_root, package):
    monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)
    assert get_package_prefix(package) == sys.prefix
    installed = os.path.join(get_package_share_directory(package), 'package.xml')
    source = os.path.join(repo_root, 'src', package, 'package.xml')
    with open(installed, 'rb') as a, open(source, 'rb') as b:
        assert a.read() == b.read(), 'stale: run make setup'
    if package != 'solartrack_msgs':  # linked, so edits show at once (CMake copies the msgs')
        assert os.path.samefile(installed, source)


def test_the_umbrella_is_a_declared_executable():
    assert 'solartrack' in console_scripts('solartrack_cli')


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_ros2_run_finds_every_console_script(ros2run_resolve, package):
    for exe in console_scripts(package):
        path = ros2run_resolve(package, exe, sys.prefix)
        assert path == os.path.join(sys.prefix, 'lib', package, exe)
        assert os.path.samefile(path, os.path.join(sys.prefix, 'bin', exe))


def test_console_script_names_are_unique_across_packages():
    names = [exe for package in PYTHON_PACKAGES for exe in console_scripts(package)]
    assert len(names) == len(set(names))


def test_umbrella_runs_through_the_ros2_run_path(ros2run_resolve, tmp_path):
    path = ros2run_resolve('solartrack_cli', 'solartrack', sys.prefix)
    result = subprocess.run([path, '--version'], capture_output=True, text=True,
                            env={'PATH': '/usr/bin:/bin'}, cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('solartrack ')


def test_resolver_rejects_unknown_packages_and_executables(ros2run_resolve):
    with pytest.raises(LookupError, match='not found'):
        ros2run_resolve('solartrack_nonexistent', 'x', sys.prefix)
    with pytest.raises(LookupError, match='0 executables'):
        ros2run_resolve('solartrack_cli', 'no_such_exe', sys.prefix)


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_packages_are_installed_in_development_mode(repo_root, package):
    source = os.path.join(repo_root, 'src', package, package)
    if not os.path.isfile(os.path.join(source, '__init__.py')):
        pytest.skip(f'{package} has no __init__.py yet')
    module = importlib.import_module(package)
    assert os.path.dirname(os.path.abspath(module.__file__)) == source


@pytest.mark.parametrize('exe, package, args, output', [
    ('solartrack', 'solartrack_cli', ['--version'], 'solartrack '),
    ('metrics', 'solartrack_engine', ['--ros-args', '-p', 'join:=maybe'],
     'metrics: error: parameter join='),
    ('supervisor', 'solartrack_supervisor', ['--ros-args', '-p', 'supervisor.tick_s:=0.0'],
     'supervisor: error: tick_s=0.0: must be in'),
])
def test_the_old_ros2_run_names_say_they_are_deprecated_and_run_the_new_executable(
        ros2run_resolve, ros_env, tmp_path, exe, package, args, output):
    """``ros2 run solartrack_tools <exe>`` keeps working for one release (issue 19)."""
    old = ros2run_resolve('solartrack_tools', exe, sys.prefix)
    assert old == os.path.join(sys.prefix, 'lib', 'solartrack_tools', exe)
    result = subprocess.run([old, *args], capture_output=True, text=True, env=ros_env,
                            cwd=tmp_path, timeout=120)
    assert result.stderr.startswith(f"solartrack_tools {exe} is deprecated: use 'ros2 run "
                                    f"{package} {exe}'"), result.stderr
    assert output in result.stdout + result.stderr, (result.stdout, result.stderr)
