from glob import glob

from setuptools import find_packages, setup

package_name = 'isac_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/sros2', glob('sros2/*.xml')),
        ('share/' + package_name + '/foxglove', glob('foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},  # colcon test runs test/ with pytest
    zip_safe=True,
    maintainer='isac-uav maintainers',
    maintainer_email='isac-uav-maintainers@users.noreply.github.com',
    description='Launch file, whole-graph run, MCAP record and replay for the isac-uav graph.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'run = isac_bringup.run:main',
            'record = isac_bringup.entry:record',
            'replay = isac_bringup.entry:replay',
            'sros2-policy = isac_bringup.sros2:main',
            'foxglove_view = isac_bringup.entry:foxglove_view',
            'foxglove-mcap = isac_bringup.foxglove_view:mcap_main',
        ],
    },
)
