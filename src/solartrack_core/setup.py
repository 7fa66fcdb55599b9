"""
Install solartrack_core, an ament_python package of the solartrack workspace.

It holds what every numerical core of the workspace shares: the kernels' compiler (numba, or
plain Python in a lean process) and the field checks of the configuration dataclasses. It
imports no other solartrack package and no ROS.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_core'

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
        "What every solartrack core shares: the kernels' compiler (numba or plain Python) "
        'and the configuration field checks.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
