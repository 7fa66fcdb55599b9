"""
Install solartrack_ephemeris, an ament_python package of the solartrack workspace.

It holds the sun position, the joint reference and the sun reference node.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_ephemeris'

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
        "Sun position (Cooper's declination and hour angle as in Section 4.1 of Palomino- "
        'Resendiz et al. 2021, doi:10.3390/math9222871; NREL SPA through pvlib) and the '
        "tracker's joint reference q*, q*', q*'': the `solartrack sun` subcommand and the "
        'sun reference node.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'sun_reference = solartrack_node.entry:sun_reference',
    ]},
)
