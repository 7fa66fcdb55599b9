"""
Install solartrack_node, an ament_python package of the solartrack workspace.

It holds the rclpy shell shared by the solartrack nodes.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_node'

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
        'The rclpy shell shared by the solartrack nodes: parameters from specs, diagnostics, '
        'QoS, timing statistics, main() with clean shutdown.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
