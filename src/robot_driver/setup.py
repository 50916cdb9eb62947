from setuptools import find_packages, setup

package_name = 'robot_driver'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'robot_driver': ['data/*.eds']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='CANopen CiA 402 master for the needle insertion and rotation drives, and the '
                'driver node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'driver_node = robot_driver.driver_node:main',
    ]},
)
