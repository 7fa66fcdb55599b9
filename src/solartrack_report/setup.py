"""
Install solartrack_report, an ament_python package of the solartrack workspace.

It holds the comparison report (`solartrack compare`): the paper's figures, the metrics
table and the pages, built from bags.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_report'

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
        "The comparison report (`solartrack compare`): the paper's figures, the metrics table "
        'and the pages, built from bags.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
