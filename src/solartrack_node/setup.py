"""Install solartrack_node, the rclpy shell shared by the solartrack nodes (ament_python)."""

from setuptools import find_packages, setup

PACKAGE = 'solartrack_node'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='solartrack maintainers',
    maintainer_email='solartrack-maintainers@example.org',
    description='The rclpy shell shared by the solartrack nodes.',
    license='Apache-2.0',
    python_requires='>=3.10',
)
