from glob import glob

from setuptools import find_packages, setup

package_name = 'isac_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},  # colcon test runs test/ with pytest
    zip_safe=True,
    maintainer='isac-uav maintainers',
    maintainer_email='isac-uav-maintainers@users.noreply.github.com',
    description='The world of the ISAC scenario (Bob, Eve, UAV kinematics, echoes, feedback), the simulated closed loop, scenario files and sim_node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = isac_sim.entry:sim_node',
        ],
    },
)
