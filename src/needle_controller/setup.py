from setuptools import find_packages, setup

package_name = 'needle_controller'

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
    description='Sliding-mode needle steering laws (Rucker et al. 2013, eq. 4-24) and the '
                'controller node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'design_study = needle_controller.design_study:main',
        'controller_node = needle_controller.controller_node:main',
    ]},
)
