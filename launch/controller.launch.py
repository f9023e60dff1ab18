"""
The controller alone, for a real ros2_control robot.

  ros2 launch passive_compensation_ros controller.launch.py params_file:=my_robot.yaml
      [effort_controller:=effort_controller] [controller:=passive_controller]

The robot's JointGroupEffortController (named by ``effort_controller``) takes the commands on
<effort_controller>/commands; joint_states come from its joint_state_broadcaster. The model is the
robot_description that robot_state_publisher offers (model.robot_description_topic: true), unless
the params file gives model.urdf.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'passive_compensation_ros'


def _controller(context):
    from passive_compensation_ros.params import scenario

    path = LaunchConfiguration('params_file').perform(context)
    name = LaunchConfiguration('controller').perform(context)
    given = scenario.load(path).get(name, {}) if path else {}
    from_topic = not (given.get('model.urdf') or given.get('model.robot_description'))
    effort = LaunchConfiguration('effort_controller').perform(context)
    return [Node(
        package=PACKAGE, executable=name, name=name, output='screen',
        parameters=([path] if path else []) + [{'model.robot_description_topic': from_topic}],
        remappings=[('effort_controller/commands', f'{effort}/commands')],
    )]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value='',
                              description='controller parameters (node_name: ros__parameters)'),
        DeclareLaunchArgument('controller', default_value='passive_controller',
                              choices=['passive_controller', 'pvfc_controller',
                                       'passive_ds_controller']),
        DeclareLaunchArgument('effort_controller', default_value='effort_controller',
                              description="the ros2_control JointGroupEffortController's name"),
        OpaqueFunction(function=_controller),
    ])
