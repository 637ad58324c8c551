"""ament_python package acls_report (build it with colcon; plain `pip install .` ignores setup.cfg)."""
from setuptools import find_packages, setup

package_name = 'acls_report'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACLS maintainers',
    maintainer_email='maintainers@acls-project.org',
    description='The run report of one landing, from its recording alone (ROS-free).',
    license='Apache-2.0',
)
