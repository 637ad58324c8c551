"""ament_python package acls_sim (build it with colcon; plain `pip install .` ignores setup.cfg)."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'acls_sim'


def _files(pattern):
    return sorted(f for f in glob(pattern) if os.path.isfile(f))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'tests', 'tests.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/scenarios', _files('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACLS maintainers',
    maintainer_email='maintainers@acls-project.org',
    description='Carrier landing simulation: the UAV, the deck, sea, ship and air, scenarios, faults; the sim node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # Executables installed to lib/acls_sim/ (found by `ros2 run acls_sim <name>`).
            # The modules are written separately; add new nodes here.
            'sim_node = acls_sim.nodes.sim_node:main',
        ],
    },
)
