"""
Check the workspace layout and the package manifests against what colcon and rosdep expect.

package.xml files are parsed with catkin_pkg, the parser colcon and rosdep use.
"""

import configparser
import importlib.metadata
import importlib.util
import os
import re
import sys

from catkin_pkg.package import parse_package
import pytest
import yaml

PYTHON_PACKAGES = ('solartrack_bag', 'solartrack_bringup', 'solartrack_cli',
                   'solartrack_control', 'solartrack_core', 'solartrack_engine',
                   'solartrack_ephemeris', 'solartrack_node', 'solartrack_report',
                   'solartrack_sim', 'solartrack_studies', 'solartrack_supervisor',
                   'solartrack_tools')
ALL_PACKAGES = PYTHON_PACKAGES + ('solartrack_msgs',)
NODE_DEPENDENCIES = {'rclpy', 'std_msgs', 'sensor_msgs', 'diagnostic_msgs', 'rosgraph_msgs',
                     'solartrack_msgs', 'solartrack_node'}
# The packages with node shells, and each one's executables (explicit entry points).
EXECUTABLES = {
    'solartrack_bag': {'player', 'recorder'},
    'solartrack_control': {'controller'},
    'solartrack_ephemeris': {'sun_reference'},
    'solartrack_sim': {'plant', 'stm32_bridge'},
    'solartrack_engine': {'metrics'},
    'solartrack_supervisor': {'supervisor'},
}
# The umbrella command's package (no node).
COMMANDS = {'solartrack_cli': {'solartrack'}}
# ROS packages a real Jazzy install has that the PyPI wheels do not (the launch files' needs).
UPSTREAM_ROS_PACKAGES = {'launch', 'launch_ros'}
# What each package's cores need (the issue and design.md), as rosdep keys.
LIBRARY_DEPENDENCIES = {
    'solartrack_ephemeris': {'python3-numpy', 'python3-scipy', 'python3-numba',
                             'python3-pvlib-pip', 'python3-pandas'},
    'solartrack_sim': {'python3-numpy', 'python3-scipy', 'python3-numba'},
    'solartrack_control': {'python3-numpy', 'python3-scipy', 'python3-numba'},
    'solartrack_bag': {'python3-numpy', 'python3-mcap-pip', 'python3-zstandard',
                       'python3-yaml'},
    'solartrack_engine': {'python3-numpy', 'python3-scipy', 'python3-numba',
                          'python3-pvlib-pip', 'python3-pandas', 'python3-mcap-pip',
                          'python3-zstandard', 'python3-yaml', 'solartrack_ephemeris',
                          'solartrack_sim', 'solartrack_control', 'solartrack_bag'},
    'solartrack_studies': {'python3-dask-distributed-pip', 'python3-pyarrow-pip',
                           'python3-matplotlib', 'solartrack_engine'},
    'solartrack_report': {'python3-numpy', 'python3-matplotlib', 'solartrack_bag'},
}
# Keys present in ros/rosdistro's rosdep/python.yaml (checked against its Aug 2026 snapshot).
UPSTREAM_ROSDEP_KEYS = {'python3-numpy', 'python3-scipy', 'python3-numba', 'python3-pandas',
                        'python3-matplotlib', 'python3-yaml', 'python3-pytest',
                        'python3-rosbags-pip', 'python3-serial'}


@pytest.fixture(scope='module')
def manifests(repo_root):
    return {name: parse_package(os.path.join(repo_root, 'src', name, 'package.xml'))
            for name in ALL_PACKAGES}


@pytest.fixture(scope='module')
def custom_rosdep_keys(repo_root):
    with open(os.path.join(repo_root, 'requirements', 'rosdep.yaml'), encoding='utf-8') as f:
        return yaml.safe_load(f)


def test_top_level_layout(repo_root):
    for path in ('README.md', 'Makefile', '.ci/run', 'pytest.ini', 'ruff.toml',
                 'requirements/requirements.txt', 'requirements/constraints.txt',
                 'scripts/setup.sh', 'docs/design.md', 'test/conftest.py'):
        assert os.path.isfile(os.path.join(repo_root, path)), path
    for path in ('.ci/run', 'scripts/setup.sh', 'scripts/run_tests.sh', 'scripts/demo.sh'):
        assert os.access(os.path.join(repo_root, path), os.X_OK), f'{path} is not executable'


@pytest.mark.parametrize('name', ALL_PACKAGES)
def test_manifest_is_format_3_and_named_after_its_directory(manifests, name):
    manifest = manifests[name]
    assert manifest.package_format == 3
    assert manifest.name == name
    manifest.validate()  # catkin_pkg's own checks: version, maintainers, licenses
    assert [m.email for m in manifest.maintainers]


def test_packages_share_one_version(manifests):
    assert len({m.version for m in manifests.values()}) == 1


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_python_package_manifest(manifests, name):
    manifest = manifests[name]
    assert manifest.get_build_type() == 'ament_python'
    exec_depends = {d.name for d in manifest.exec_depends}
    if name in EXECUTABLES:
        assert NODE_DEPENDENCIES <= exec_depends
    assert LIBRARY_DEPENDENCIES.get(name, set()) <= exec_depends


def test_msgs_manifest(manifests):
    manifest = manifests['solartrack_msgs']
    assert manifest.get_build_type() == 'ament_cmake'
    assert {d.name for d in manifest.buildtool_depends} == {'ament_cmake',
                                                            'rosidl_default_generators'}
    assert 'std_msgs' in {d.name for d in manifest.build_depends}
    assert 'std_msgs' in {d.name for d in manifest.exec_depends}
    assert 'rosidl_default_runtime' in {d.name for d in manifest.exec_depends}
    assert [g.name for g in manifest.member_of_groups] == ['rosidl_interface_packages']


def test_bag_test_only_dependencies(manifests):
    """mcap-ros2-support is the tests' independent reader; rosbags also runs (hashes, sqlite3)."""
    manifest = manifests['solartrack_bag']
    test_depends = {d.name for d in manifest.test_depends}
    exec_depends = {d.name for d in manifest.exec_depends}
    assert 'python3-mcap-ros2-support-pip' in test_depends - exec_depends
    assert 'python3-rosbags-pip' in exec_depends


def test_every_dependency_key_resolves(manifests, custom_rosdep_keys, repo_root):
    """Each key is a workspace package, a ROS package in the venv, or a known rosdep key."""
    share = os.path.join(sys.prefix, 'share', 'ament_index', 'resource_index', 'packages')
    ros_packages = set(os.listdir(share)) if os.path.isdir(share) else set()
    unknown = set()
    for manifest in manifests.values():
        for dep in (manifest.build_depends + manifest.buildtool_depends + manifest.exec_depends
                    + manifest.test_depends):
            if not (dep.name in ALL_PACKAGES or dep.name in ros_packages
                    or dep.name in UPSTREAM_ROSDEP_KEYS or dep.name in custom_rosdep_keys
                    or dep.name in UPSTREAM_ROS_PACKAGES):
                unknown.add((manifest.name, dep.name))
    assert unknown == set()


def test_custom_rosdep_keys_are_pip_or_apt_rules(custom_rosdep_keys):
    assert custom_rosdep_keys
    for key, rules in custom_rosdep_keys.items():
        assert key not in UPSTREAM_ROSDEP_KEYS, f'{key} already exists upstream'
        for os_name in ('debian', 'ubuntu'):
            assert os_name in rules, (key, os_name)
        if key.endswith('-pip'):
            for os_name, rule in rules.items():
                assert rule['pip']['packages'], (key, os_name)


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_python_package_scaffolding(repo_root, name):
    directory = os.path.join(repo_root, 'src', name)
    marker = os.path.join(directory, 'resource', name)
    assert os.path.isfile(marker) and os.path.getsize(marker) == 0
    config = configparser.ConfigParser()
    config.read(os.path.join(directory, 'setup.cfg'))
    assert config['develop']['script_dir'] == f'$base/lib/{name}'
    assert config['install']['install_scripts'] == f'$base/lib/{name}'
    with open(os.path.join(directory, 'setup.py'), encoding='utf-8') as f:
        source = f.read()
    assert f"PACKAGE_NAME = '{name}'" in source
    assert 'find_packages(' in source


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_entry_points_name_every_node_module(repo_root, name):
    """
    setup.py lists its executables explicitly; each nodes/<exe>.py with main() is one.

    A node's executable is ``solartrack_node.entry:<exe>`` (a stop during its imports is a
    clean exit), which runs the module that solartrack_node.entry.NODES names.
    """
    from solartrack_node import entry
    with open(os.path.join(repo_root, 'src', name, 'setup.py'), encoding='utf-8') as f:
        text = f.read()
    through_entry = dict(re.findall(r"'(\w+) = solartrack_node\.entry:(\w+)'", text))
    assert all(exe == function for exe, function in through_entry.items()), through_entry
    assert not re.findall(r"'(\w+) = [\w.]+\.nodes\.\w+:main'", text), \
        'a node executable that does not start in solartrack_node.entry'
    listed = {exe: entry.NODES[exe].partition(':')[0] for exe in through_entry}
    listed.update(re.findall(r"'(\w+) = ([\w.]+\.cli):main'", text))    # the command line
    assert set(listed) == EXECUTABLES.get(name, set()) | COMMANDS.get(name, set())
    nodes = os.path.join(repo_root, 'src', name, name, 'nodes')
    modules = set()
    if os.path.isdir(nodes):
        for filename in os.listdir(nodes):
            if filename.endswith('.py') and not filename.startswith('_'):
                with open(os.path.join(nodes, filename), encoding='utf-8') as f:
                    if re.search(r'^def main\(', f.read(), re.M):
                        modules.add(f'{name}.nodes.{filename[:-3]}')
    assert modules <= set(listed.values())
    for exe, module in listed.items():
        spec = importlib.util.find_spec(module)
        assert spec is not None, f'{exe} = {module}: no such module'


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_installed_metadata_version_matches_package_xml(manifests, name):
    assert importlib.metadata.version(name) == manifests[name].version


def test_cmakelists_lists_every_message(repo_root):
    directory = os.path.join(repo_root, 'src', 'solartrack_msgs')
    with open(os.path.join(directory, 'CMakeLists.txt'), encoding='utf-8') as f:
        listed = sorted(re.findall(r'"(msg/\w+\.msg)"', f.read()))
    on_disk = sorted(f'msg/{f}' for f in os.listdir(os.path.join(directory, 'msg'))
                     if f.endswith('.msg'))
    assert listed == on_disk
    assert on_disk  # four messages, see docs/design.md
