"""ament_python package acls_control (build it with colcon; plain `pip install .` ignores setup.cfg)."""
from setuptools import find_packages, setup

package_name = 'acls_control'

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
    description='Carrier landing control: guidance, deck predictor, LQTI, MPC, ACLS, supervisor, runner; their nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # Executables installed to lib/acls_control/ (found by `ros2 run acls_control <name>`).
            # The modules are written separately; add new nodes here.
            'guidance_node = acls_control.nodes.guidance_node:main',
            'controller_node = acls_control.nodes.controller_node:main',   # hosts any registered kind
            'lqti_node = acls_control.nodes.lqti_node:main',
            'mpc_node = acls_control.nodes.mpc_node:main',
            'deck_predictor_node = acls_control.nodes.deck_predictor_node:main',
            'supervisor_node = acls_control.nodes.supervisor_node:main',
        ],
    },
)
