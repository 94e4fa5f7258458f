from glob import glob

from setuptools import find_packages, setup

package_name = 'isac_sensing'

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
    description="The ISAC sensing front end: picks Bob's echo of each slot and publishes his range.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sensing_node = isac_sensing.entry:sensing_node',
        ],
    },
)
