from setuptools import find_packages, setup

package_name = 'isac_experiments'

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
    description='Experiments on the simulated closed loop: batch Monte-Carlo runs on Dask, the paper figures, the studies, parameter sweeps.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'isac-reproduce = isac_experiments.reproduce:main',
            'isac-sweep = isac_experiments.sweep:main',
        ],
    },
)
