from setuptools import find_packages, setup

package_name = 'acm_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ACM project',
    maintainer_email='acm@example.invalid',
    description='The ROS 2 side every ACM node shares: messages, raw CDR codecs, node runtime.',
    license='Apache-2.0',
)
