"""
A scenario on a ROS 2 Jazzy install: robot_sim, a controller, robot_state_publisher, RViz.

The recorder and RViz are optional.

  ros2 launch passive_compensation_ros sim.launch.py scenario:=two_link_circle.yaml
      [controller:=pvfc_controller] [record:=true] [rviz:=true]

``scenario`` is a file of the package's config/ folder or a path. robot_sim runs in realtime
here (a launch file is for looking at a run; run_scenario is the lockstep job).
robot_state_publisher gets the URDF of robot_sim's model (locked joints fixed) and publishes /tf
from joint_states.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'passive_compensation_ros'


def _scenario_path(name: str) -> str:
    if os.path.isfile(name):
        return os.path.abspath(name)
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def _nodes(context):
    from passive_compensation_ros.params import build, scenario, schema

    path = _scenario_path(LaunchConfiguration('scenario').perform(context))
    params = scenario.load(path)
    urdf = build.model(params.get('robot_sim', {})).urdf()
    controller = LaunchConfiguration('controller').perform(context)
    # The baselines take the model and the field from the passive_controller section (as
    # run_scenario does), their own section over it.
    own = schema.node_schema(controller)
    shared = [] if controller == 'passive_controller' else [
        {k: v for k, v in params.get('passive_controller', {}).items() if k in own}]
    return [
        Node(package=PACKAGE, executable='robot_sim', name='robot_sim', output='screen',
             parameters=[path, {'mode': 'realtime', 'duration': 0.0}]),
        Node(package=PACKAGE, executable=controller, name=controller, output='screen',
             parameters=shared + [path]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             parameters=[{'robot_description': urdf}], output='screen'),
        Node(package=PACKAGE, executable='mcap_recorder', name='mcap_recorder', output='screen',
             condition=IfCondition(LaunchConfiguration('record'))),
        Node(package='rviz2', executable='rviz2', output='screen',
             arguments=['-d', os.path.join(get_package_share_directory(PACKAGE), 'rviz',
                                           'passive_compensation.rviz')],
             condition=IfCondition(LaunchConfiguration('rviz'))),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='fig6_lines.yaml',
                              description="a scenario YAML of the package's config/ or a path"),
        DeclareLaunchArgument('controller', default_value='passive_controller',
                              choices=['passive_controller', 'pvfc_controller',
                                       'passive_ds_controller']),
        DeclareLaunchArgument('record', default_value='false',
                              description='run mcap_recorder (runs/recording-<time>.mcap)'),
        DeclareLaunchArgument('rviz', default_value='false', description='start rviz2'),
        OpaqueFunction(function=_nodes),
    ])
