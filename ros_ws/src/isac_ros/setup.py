from setuptools import find_packages, setup

package_name = 'isac_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},  # colcon test runs test/ with pytest
    zip_safe=True,
    maintainer='isac-uav maintainers',
    maintainer_email='isac-uav-maintainers@users.noreply.github.com',
    description='The ROS 2 glue every isac-uav node uses: the slot node base, parameters declared from their specs, QoS from the topic contract, message conversions, the entry-point body.',
    license='Apache-2.0',
)
