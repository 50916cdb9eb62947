from setuptools import find_packages, setup

package_name = 'needle_experiments'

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
    description='Experiment and rig tooling: send_goal, retract, experiment runner and '
                'reports.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'calibrate_curvature = needle_experiments.calibrate_curvature:main',
        'effects_experiment = needle_experiments.effects_experiment:main',
        'latency_benchmark = needle_experiments.latency_benchmark:main',
        'experiment_report = needle_experiments.run_experiment:report_main',
        'run_experiment = needle_experiments.run_experiment:main',
        'send_goal = needle_experiments.send_goal:main',
        'retract = needle_experiments.retract_node:main',
    ]},
)
