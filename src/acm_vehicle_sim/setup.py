from glob import glob

from setuptools import find_packages, setup

package_name = 'acm_vehicle_sim'

data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
config_files = sorted(glob('config/*.yaml'))
if config_files:
    data_files.append(('share/' + package_name + '/config', config_files))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACM project',
    maintainer_email='acm@example.invalid',
    description='Chassis simulation node and the acm-sim command line launcher.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'chassis = acm_vehicle_sim.chassis.node:main',
            'acm-sim = acm_vehicle_sim.cli.main:main',
        ],
    },
)
