"""
Install solartrack_engine, an ament_python package of the solartrack workspace.

It holds the offline engine (the closed loop of the cores, `solartrack simulate`), the
tracking and energy metrics offline and live, the metrics node, replay and the recovery runs.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_engine'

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
        'The offline engine (`solartrack simulate`, `solartrack replay`), the tracking and '
        'energy metrics, offline and live, and the metrics node.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'metrics = solartrack_node.entry:metrics',
    ]},
)
