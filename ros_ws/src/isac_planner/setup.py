from glob import glob

from setuptools import find_packages, setup

package_name = 'isac_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},  # colcon test runs test/ with pytest
    zip_safe=True,
    maintainer='isac-uav maintainers',
    maintainer_email='isac-uav-maintainers@users.noreply.github.com',
    description='Per-slot secure UAV trajectory design by successive convex approximation (CasADi/IPOPT).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner_node = isac_planner.entry:planner_node',
            'jammer_node = isac_planner.entry:jammer_node',
        ],
    },
)
