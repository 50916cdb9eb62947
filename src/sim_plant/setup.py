from setuptools import find_packages, setup

package_name = 'sim_plant'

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
    description='Simulated needle rig: CiA 402 drives on a python-can bus, the true tip through '
                'model (1), a simulated 5-DOF tracker.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'sim_plant_node = sim_plant.sim_plant_node:main',
    ]},
)
