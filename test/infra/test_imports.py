"""
The package map of docs/design.md holds: each package imports only what its row allows.

The reader is Python's own ``ast``: every ``import`` and ``from ... import`` in a package's
modules, at any depth (a lazy import inside a function counts the same). A package's node
shells (``<pkg>/nodes/``) are judged with the package. The table below is docs/design.md's
"may import" column; a test checks that the two say the same.
"""

import ast
import os
import re

import pytest

#: Workspace packages each package may import (docs/design.md, the package map).
MAY_IMPORT = {
    'solartrack_cli': set(),
    'solartrack_core': set(),
    'solartrack_msgs': set(),
    'solartrack_node': {'solartrack_core'},
    'solartrack_bag': {'solartrack_cli', 'solartrack_node'},
    'solartrack_ephemeris': {'solartrack_bag', 'solartrack_core', 'solartrack_msgs',
                             'solartrack_node'},
    'solartrack_control': {'solartrack_bag', 'solartrack_core', 'solartrack_ephemeris',
                           'solartrack_msgs', 'solartrack_node'},
    'solartrack_sim': {'solartrack_bag', 'solartrack_core', 'solartrack_ephemeris',
                       'solartrack_msgs', 'solartrack_node'},
    'solartrack_supervisor': {'solartrack_bag', 'solartrack_cli', 'solartrack_core',
                              'solartrack_ephemeris', 'solartrack_msgs', 'solartrack_node'},
    'solartrack_engine': {'solartrack_bag', 'solartrack_cli', 'solartrack_control',
                          'solartrack_core', 'solartrack_ephemeris', 'solartrack_msgs',
                          'solartrack_node', 'solartrack_sim'},
    'solartrack_report': {'solartrack_bag', 'solartrack_cli'},
    'solartrack_studies': {'solartrack_cli', 'solartrack_control', 'solartrack_engine',
                           'solartrack_ephemeris', 'solartrack_sim'},
    'solartrack_bringup': {'solartrack_bag', 'solartrack_cli', 'solartrack_control',
                           'solartrack_engine', 'solartrack_msgs', 'solartrack_node',
                           'solartrack_sim'},
    'solartrack_tools': set(),
}
#: Libraries only one package may import: the studies' cluster and table.
ONLY_IN = {'dask': 'solartrack_studies', 'distributed': 'solartrack_studies',
           'pyarrow': 'solartrack_studies'}
#: Packages whose cores (outside nodes/) import no ROS client library (shared/STYLE.md).
PURE_CORES = ('solartrack_cli', 'solartrack_control', 'solartrack_core', 'solartrack_engine',
              'solartrack_ephemeris', 'solartrack_report', 'solartrack_sim',
              'solartrack_studies', 'solartrack_supervisor')
ROS_CLIENT = {'rclpy'}


def imports_of(repo_root, package):
    """Yield ``(relative path, top-level module)`` for every absolute import in a package."""
    root = os.path.join(repo_root, 'src', package, package)
    for directory, _, files in os.walk(root):
        for name in files:
            if not name.endswith('.py'):
                continue
            path = os.path.join(directory, name)
            with open(path, encoding='utf-8') as f:
                tree = ast.parse(f.read(), path)
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    modules = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    modules = [node.module]
                else:
                    continue
                for module in modules:
                    yield os.path.relpath(path, root), module.split('.')[0]


def packages(repo_root):
    return sorted(name for name in os.listdir(os.path.join(repo_root, 'src'))
                  if os.path.isfile(os.path.join(repo_root, 'src', name, 'package.xml')))


def test_the_table_names_every_package(repo_root):
    assert sorted(MAY_IMPORT) == packages(repo_root)


@pytest.mark.parametrize('package', sorted(MAY_IMPORT))
def test_a_package_imports_only_what_its_row_allows(repo_root, package):
    found = {}
    for path, top in imports_of(repo_root, package):
        if top.startswith('solartrack_') and top != package:
            found.setdefault(top, path)
        if top in ONLY_IN and ONLY_IN[top] != package:
            found.setdefault(top, path)
    # A library of ONLY_IN is never in a row, so its use outside its package is extra too.
    extra = {top: path for top, path in found.items() if top not in MAY_IMPORT[package]}
    assert extra == {}, f'{package} imports outside its row of the package map: {extra}'


@pytest.mark.parametrize('package', PURE_CORES)
def test_a_core_imports_no_ros_client_library(repo_root, package):
    bad = sorted({path for path, top in imports_of(repo_root, package)
                  if top in ROS_CLIENT and not path.startswith('nodes' + os.sep)})
    assert bad == [], f'{package}: ROS imports outside nodes/: {bad}'


def test_the_design_doc_table_says_the_same(repo_root):
    with open(os.path.join(repo_root, 'docs', 'design.md'), encoding='utf-8') as f:
        text = f.read()
    rows = {}
    for line in text.splitlines():
        match = re.match(r'^\| `(solartrack_\w+)` \|[^|]*\|[^|]*\| ([^|]*) \|$', line)
        if match:
            allowed = set(re.findall(r'`(solartrack_\w+)`', match[2]))
            rows[match[1]] = allowed
    assert rows == MAY_IMPORT
