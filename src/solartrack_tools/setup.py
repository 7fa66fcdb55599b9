"""
Install solartrack_tools, an ament_python package of the solartrack workspace.

It holds the solartrack command, the offline engine, the report and the metrics node.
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
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='solartrack maintainers',
    maintainer_email='solartrack-maintainers@example.org',
    description=(
        'The `solartrack` command: the offline simulation engine (`solartrack simulate`), '
        'tracking and energy metrics and the comparison report (`solartrack compare`).'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'solartrack = solartrack_tools.cli:main',
        'metrics = solartrack_node.entry:metrics',
        'supervisor = solartrack_node.entry:supervisor',
    ]},
)
