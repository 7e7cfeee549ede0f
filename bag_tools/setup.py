from setuptools import find_packages, setup

package_name = 'bag_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'foxglove_layout.json']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACM project',
    maintainer_email='acm@example.invalid',
    description='Bag recorder node and the bag-tools analysis command.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = bag_tools.recorder_node:main',
            'bag-tools = bag_tools.cli:main',
        ],
    },
)
