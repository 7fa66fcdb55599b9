"""
Install solartrack_studies, an ament_python package of the solartrack workspace.

It holds the studies (`solartrack sweep`): many offline engine runs from one spec on a
Dask cluster, their Parquet results table and its report. The only package that needs dask
and pyarrow.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_studies'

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
        'Studies on Dask (`solartrack sweep`): many offline engine runs from one spec, a '
        'Parquet results table, Pareto fronts and sensitivities.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
)
