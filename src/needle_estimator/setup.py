from setuptools import find_packages, setup

package_name = 'needle_estimator'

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
    description='Error-state Kalman filter on SE(3) fusing 5-DOF tip samples with model (1); '
                'curvature calibration; estimator node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'estimator_study = needle_estimator.estimator_study:main',
        'estimator_node = needle_estimator.estimator_node:main',
    ]},
)
