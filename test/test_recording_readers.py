"""
Every scenario's recording, read by two readers that share no code with ours or each other.

rosbags (Python, its own message definitions) and Foxglove's TypeScript MCAP reader with its ROS 2
decoder (test/js: @mcap/core, @mcap/support, @foxglove/rosmsg2-serialization; the same stack as
Foxglove's app). Both must find /robot_description, /tf, /tf_static and the markers with the
right types, one /tf message per state, and the same decoded values (the same CDR bytes decoded
twice: equal doubles, no tolerance).
"""

import importlib.util
import json
import os
import shutil
import subprocess

from conftest import ROOT
import numpy as np
from passive_compensation_ros.params import scenario
from passive_compensation_ros.recording import runs
from passive_compensation_ros.studies import run_scenario
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

JS = ROOT / 'test' / 'js'
HAVE_MUJOCO = importlib.util.find_spec('mujoco') is not None


def _scenario(path):
    """Return a scenario to record: one on the MuJoCo plant skips, saying why, without MuJoCo."""
    plant = scenario.load(path).get('robot_sim', {}).get('plant.type', 'rk4')
    needs = plant == 'mujoco' and not HAVE_MUJOCO
    return pytest.param(path.stem, marks=pytest.mark.skipif(
        needs, reason='its plant is MuJoCo (pip install mujoco; Python 3.11 or newer)'))


SCENARIOS = [_scenario(p) for p in sorted((ROOT / 'config').glob('*.yaml'))]  # every scenario
TYPES = {
    '/robot_description': 'std_msgs/msg/String',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    '/passive_controller/markers': 'visualization_msgs/msg/MarkerArray',
    '/joint_states': 'sensor_msgs/msg/JointState',
}


def _typescript(path) -> dict:
    node = shutil.which('node')
    if node is None:
        pytest.skip('Node.js is not installed: the TypeScript reader cannot run')
    if not (JS / 'node_modules' / '@mcap' / 'core').is_dir():
        pytest.skip('the TypeScript reader is not installed: npm ci --prefix test/js')
    out = subprocess.run([node, str(JS / 'read_mcap.mjs'), str(path)], capture_output=True,
                         text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _rosbags(path) -> dict:
    Reader = pytest.importorskip('rosbags.rosbag2', reason='rosbags cross-checks').Reader
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    out = {'types': {}, 'tf': [], 'joint_states': [], 'markers': None, 'robot_description': None}
    with Reader(path) as rb:
        for c in rb.connections:
            out['types'][c.topic] = c.msgtype
        wanted = [c for c in rb.connections if c.topic in TYPES]
        for conn, _, raw in rb.messages(wanted):
            m = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == '/robot_description':
                out['robot_description'] = m.data
            elif conn.topic == '/joint_states':
                out['joint_states'].append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
            elif conn.topic == '/passive_controller/markers':
                out['markers'] = [{'id': k.id, 'type': k.type, 'frame': k.header.frame_id,
                                   'points': [[p.x, p.y, p.z] for p in k.points]}
                                  for k in m.markers]
            elif conn.topic in ('/tf', '/tf_static'):
                out['tf'].append({'static': conn.topic == '/tf_static', 'transforms': [
                    {'parent': t.header.frame_id, 'child': t.child_frame_id,
                     'stamp': t.header.stamp.sec + 1e-9 * t.header.stamp.nanosec,
                     'translation': [t.transform.translation.x, t.transform.translation.y,
                                     t.transform.translation.z]}
                    for t in m.transforms]})
    return out


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_both_readers_find_the_robot_its_frames_and_the_markers(tmp_path, scenario):
    run_scenario.run(str(ROOT / 'config' / f'{scenario}.yaml'), str(tmp_path), duration=0.3,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    path = tmp_path / 'run.mcap'
    ts, rb = _typescript(path), _rosbags(path)
    for topic, kind in TYPES.items():
        assert ts['topics'][topic]['type'] == rb['types'][topic] == kind, topic
        assert ts['topics'][topic]['encoding'] == 'cdr', topic
        assert ts['topics'][topic]['schema_encoding'] == 'ros2msg', topic
    # one /tf message per state, stamped as the state, and one /tf_static
    moving = [m for m in ts['tf'] if not m['static']]
    assert ts['topics']['/tf']['count'] == ts['topics']['/joint_states']['count'] == len(moving)
    assert ts['topics']['/tf_static']['count'] == 1
    assert [m['transforms'][0]['stamp'] for m in moving] == ts['joint_states']
    # the two readers decode the same values
    assert ts['tf'] == rb['tf'] and ts['joint_states'] == rb['joint_states']
    assert ts['markers'] == rb['markers'] and ts['markers']
    # the URDF is the plant's, locked joints fixed; its links are the frames /tf moves
    run = runs.load(str(path))
    assert ts['robot_description'] == rb['robot_description'] == run.plant_model().urdf()
    children = {t['child'] for m in ts['tf'] for t in m['transforms']}
    import pinocchio as pin

    links = {f.name for f in pin.buildModelFromXML(ts['robot_description']).frames
             if str(f.type).endswith('BODY')}
    assert children <= links and len(children) >= run.plant_model().n
    assert np.isfinite(np.array([t['translation'] for m in moving for t in m['transforms']])).all()
