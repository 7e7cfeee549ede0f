from glob import glob

from setuptools import find_packages, setup

package_name = 'driver_scenarios'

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
    package_data={package_name: ['data/*.yaml']},
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACM project',
    maintainer_email='acm@example.invalid',
    description='Scripted driver input scenarios published as ROS 2 messages.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'driver = driver_scenarios.driver_node:main',
        ],
    },
)
