"""
Install solartrack_sim, an ament_python package of the solartrack workspace.

It holds the simulated tracker and the plant node.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_sim'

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
        'Simulation of the two-axis azimuth/elevation solar tracker: the plant of Eq. '
        '(38) of Palomino-Resendiz et al. 2021 (doi:10.3390/math9222871), actuators, '
        'encoders, disturbances and the energy model; the plant node and the serial '
        'bridge to the STM32 test bed.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'plant = solartrack_node.entry:plant',
        'stm32_bridge = solartrack_node.entry:stm32_bridge',
    ]},
)
