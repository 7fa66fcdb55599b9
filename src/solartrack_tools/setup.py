"""
Install solartrack_tools, an ament_python package of the solartrack workspace.

Deprecated: it holds only the old ``ros2 run solartrack_tools ...`` names (shell scripts in
lib/solartrack_tools/, installed as data files so that they do not take the new executables'
names in a shared bin/), each printing a deprecation line and running the new executable.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_tools'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('lib/' + PACKAGE_NAME, ['scripts/metrics', 'scripts/supervisor', 'scripts/solartrack']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='solartrack maintainers',
    maintainer_email='solartrack-maintainers@example.org',
    description=(
        'Deprecated: the old ros2 run names of the metrics node, the supervisor and the '
        'solartrack command, kept for one release.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
