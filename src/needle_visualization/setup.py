from setuptools import find_packages, setup

package_name = 'needle_visualization'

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
    description='Markers of an insertion for RViz: the needle path, the target, the error bound '
                '(14) and the unreachable torus (6).',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'markers_node = needle_visualization.markers_node:main',
    ]},
)
