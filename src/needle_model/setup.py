from setuptools import find_packages, setup

package_name = 'needle_model'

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
    description='Pure kinematic model of a bevel-tipped needle: unicycle model (1), closed form '
                '(7)-(9), tip error (2)-(3); the true needle of the sim and studies.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
    ]},
)
