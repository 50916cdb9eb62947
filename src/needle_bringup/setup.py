"""needle_bringup: installs the repository's config/ (the profiles' source) into share/."""

from collections import defaultdict
import os

from setuptools import find_packages, setup

package_name = 'needle_bringup'
here = os.path.dirname(os.path.abspath(__file__))
#: The repository's top-level config/ stays the only source of the parameter files.
config = os.path.join(here, '..', '..', 'config')


def config_files():
    """(share/needle_bringup/config/SUBDIR, [files]) for every YAML file under config/."""
    groups = defaultdict(list)
    for root, _, files in os.walk(config):
        sub = os.path.relpath(root, config)
        for name in sorted(files):
            if name.endswith(('.yaml', '.yml')):
                dest = os.path.normpath(os.path.join('share', package_name, 'config', sub))
                groups[dest].append(os.path.relpath(os.path.join(root, name)))  # from the cwd
    return sorted(groups.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *config_files(),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='The sim and rig parameter profiles, the graph description, and its bring-up.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bringup = needle_bringup.bringup:main',
        ]
    },
)
