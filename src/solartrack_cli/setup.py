"""
Install solartrack_cli, an ament_python package of the solartrack workspace.

It holds the `solartrack` umbrella command, which finds its subcommands in the other
packages by module name, and what every subcommand shares (argument errors, output
directories). It imports no other solartrack package.
"""

from setuptools import find_packages, setup

PACKAGE_NAME = 'solartrack_cli'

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
        'The `solartrack` umbrella command and what its subcommands share (argument parsing, '
        'errors); the subcommands live in the packages that do the work.'
    ),
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={'console_scripts': [
        'solartrack = solartrack_cli.cli:main',
    ]},
)
