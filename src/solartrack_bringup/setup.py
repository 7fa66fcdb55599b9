"""
Install solartrack_bringup, an ament_python package of the solartrack workspace.

It holds the solartrack graph, described once: its plan (solartrack_bringup.graph), the
``solartrack up`` launcher (solartrack_bringup.up), and the launch and parameter files.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_bringup'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE_NAME + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='solartrack maintainers',
    maintainer_email='solartrack-maintainers@example.org',
    description=(
        'The solartrack graph: its plan, the `solartrack up` launcher, and the launch and '
        'parameter files (sun reference, plant or STM32 bridge, controller, metrics, '
        'supervisor, recorder).'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
