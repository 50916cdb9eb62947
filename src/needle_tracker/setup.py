from setuptools import find_packages, setup

package_name = 'needle_tracker'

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
    description='NDI Aurora tracker over ndicapi: 5-DOF coil samples, frame time stamps, '
                'registration to needle_base (Sec. IX-B); tracker node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'tracker_node = needle_tracker.tracker_node:main',
    ]},
)
