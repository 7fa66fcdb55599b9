"""
Install solartrack_bag, an ament_python package of the solartrack workspace.

It holds rosbag2-compatible MCAP bags, the recorder and the player nodes.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_bag'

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
        'rosbag2-compatible MCAP bags without rosbag2: writer, reader and CDR codec; the '
        'recorder and player nodes.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'recorder = solartrack_node.entry:recorder',
        'player = solartrack_node.entry:player',
    ]},
)
