from setuptools import find_packages, setup

package_name = 'needle_testing'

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
    description='Support for the needle steering tests: timing a reaction from outside, host '
                'stalls against a budget.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
    ]},
)
