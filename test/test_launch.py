"""The launch files (launch/*.launch.py): they load and describe the nodes a user expects."""

import importlib.util

from conftest import ROOT
import pytest

REASON = ('launch and launch_ros are not installed (a ROS 2 Jazzy install has them; no PyPI wheel '
          'exists): source /opt/ros/jazzy/setup.bash to run these tests')
launch = pytest.importorskip('launch', reason=REASON)
pytest.importorskip('launch_ros', reason=REASON)


def load(name: str):
    """Import launch/<name>.launch.py; its package share folder is this repository."""
    spec = importlib.util.spec_from_file_location(name, ROOT / 'launch' / f'{name}.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.get_package_share_directory = lambda package: str(ROOT)  # as colcon installs it
    return module


def expand(description, arguments):
    """Return (context, nodes) as `ros2 launch` makes them with these arguments."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    context = launch.LaunchContext()
    for action in description.entities:
        if isinstance(action, DeclareLaunchArgument):
            context.launch_configurations[action.name] = action.default_value[0].text
    context.launch_configurations.update(arguments)
    nodes = []
    for action in description.entities:
        if isinstance(action, OpaqueFunction):
            nodes += action.execute(context)
    return context, nodes


def text(context, value) -> str:
    from launch.utilities import perform_substitutions

    return value if isinstance(value, str) else perform_substitutions(context, list(value))


def test_sim_launch_describes_the_scenario_nodes():
    description = load('sim').generate_launch_description()
    assert [a.name for a in description.get_launch_arguments()] == [
        'scenario', 'controller', 'record', 'rviz']
    context, nodes = expand(description, {'scenario': 'two_link_circle.yaml'})
    assert [n.node_executable for n in nodes] == [
        'robot_sim', 'passive_controller', 'robot_state_publisher', 'mcap_recorder', 'rviz2']
    (rsp_parameters,) = nodes[2]._Node__parameters
    urdf = {text(context, k): v for k, v in rsp_parameters.items()}['robot_description']
    assert '<robot' in text(context, urdf) and 'joint2' in text(context, urdf)
    assert nodes[3].condition.evaluate(context) is False  # record:=false
    assert (ROOT / 'rviz' / 'passive_compensation.rviz').is_file()


def test_controller_launch_remaps_to_the_effort_controller(tmp_path):
    params = tmp_path / 'robot.yaml'
    params.write_text('passive_controller:\n  ros__parameters:\n    beta: 2.0\n')
    description = load('controller').generate_launch_description()
    assert [a.name for a in description.get_launch_arguments()] == [
        'params_file', 'controller', 'effort_controller']
    context, (node,) = expand(description, {'params_file': str(params),
                                            'effort_controller': 'arm_effort_controller'})
    assert node.node_executable == 'passive_controller'
    remaps = [(text(context, a), text(context, b)) for a, b in node._Node__remappings]
    assert remaps == [('effort_controller/commands', 'arm_effort_controller/commands')]
