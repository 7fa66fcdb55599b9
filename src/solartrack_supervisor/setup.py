"""
Install solartrack_supervisor, an ament_python package of the solartrack workspace.

It holds the supervisor: the mode machine and its plans (core), the trajectory shaping of
its moves, and the node with its message glue.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_supervisor'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='solartrack maintainers',
    maintainer_email='solartrack-maintainers@example.org',
    description=(
        'The supervisor: modes (TRACK, STOW, MANUAL, FAULT), plans and their trajectory '
        'shaping, and its node with the set_mode, goto and reset services.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'supervisor = solartrack_node.entry:supervisor',
    ]},
)
