"""ament_python package acls_bringup (build it with colcon; plain `pip install .` ignores setup.cfg)."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'acls_bringup'


def _files(pattern):
    return sorted(f for f in glob(pattern) if os.path.isfile(f))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # every node's params file (`ros2 run <pkg> <node> --ros-args --params-file .../config/<node>.yaml`)
        ('share/' + package_name + '/config', _files('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACLS maintainers',
    maintainer_email='maintainers@acls-project.org',
    description='Bringing up the acls landing graph: the launcher and every node\'s params file.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'launch_landing = acls_bringup.launcher:main',
        ],
    },
)
