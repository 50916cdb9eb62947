from setuptools import find_packages, setup

package_name = 'needle_bag_tools'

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
    description='Bag and topic tools standing in for rosbag2 and ros2cli: record, echo, '
                'bag_info (with the recovery of unfinished bags).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'record = needle_bag_tools.record_node:main',
        'echo = needle_bag_tools.echo_node:main',
        'bag_info = needle_bag_tools.bag_info:main',
    ]},
)
