"""
Install solartrack_control, an ament_python package of the solartrack workspace.

It holds the tracking controllers and the controller node.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_control'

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
        'Tracking controllers for the solar tracker: the adaptive active disturbance '
        'rejection controller of Palomino-Resendiz et al. 2021 (doi:10.3390/math9222871), '
        'ASSC, LADRC and PID, with their observers and gain checks; the controller node.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'controller = solartrack_node.entry:controller',
    ]},
)
