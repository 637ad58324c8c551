"""ament_python package acls_tools (build it with colcon; plain `pip install .` ignores setup.cfg)."""
from setuptools import find_packages, setup

package_name = 'acls_tools'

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
    description='The acls tools: Monte Carlo campaigns (runner or graph), Table 2 and the sweep, validate.',
    license='Apache-2.0',
)
