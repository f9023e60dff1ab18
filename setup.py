from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'passive_compensation_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The nodes' parameter schemas (params/schema.py reads them beside itself).
    package_data={package_name: ['params/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{package_name}']),
        (f'share/{package_name}', ['package.xml']),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
        (os.path.join('share', package_name, 'config', 'studies'), glob('config/studies/*.yaml')),
        (os.path.join('share', package_name, 'urdf'), glob('urdf/*.urdf')),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
        (os.path.join('share', package_name, 'rviz'), glob('rviz/*.rviz')),
        (os.path.join('share', package_name, 'foxglove'), glob('foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='passive_compensation_ros maintainers',
    maintainer_email='maintainers@passive-compensation-ros.invalid',
    description=(
        'Passive compensation of nonlinear robot dynamics (Duindam et al. 2004) for ROS 2 Jazzy'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'robot_sim = passive_compensation_ros.nodes.robot_sim:main',
            'passive_controller = passive_compensation_ros.nodes.passive_controller:main',
            'pvfc_controller = passive_compensation_ros.nodes.pvfc_controller:main',
            'passive_ds_controller = passive_compensation_ros.nodes.passive_ds_controller:main',
            'compare = passive_compensation_ros.studies.compare:main',
            'mcap_recorder = passive_compensation_ros.nodes.mcap_recorder:main',
            'mcap_replay = passive_compensation_ros.nodes.mcap_replay:main',
            'run_scenario = passive_compensation_ros.studies.run_scenario:main',
            'plot_run = passive_compensation_ros.analysis.plot_run:main',
            'viewer = passive_compensation_ros.nodes.viewer:main',
            'study = passive_compensation_ros.studies.study:main',
        ],
    },
)
