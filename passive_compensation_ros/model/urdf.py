"""
URDF text of a model (ROS-free): what robot_sim publishes as robot_description.

``planar_urdf`` writes the built-in planar arms (uniform slender rods, as RobotModel.planar builds
them, and urdf/two_link.urdf for two links). ``lock_joints`` turns joints of a URDF into fixed
ones at given positions, so that robot_state_publisher, RViz and Foxglove see the robot the
controller sees (a locked revolute joint's rotation, or a prismatic joint's offset, goes into
the joint's origin).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin


def planar_urdf(lengths, masses, inertias=None, name: str = 'planar_arm') -> str:
    """Return the URDF of a planar arm of slender rods, joints about z (RobotModel.planar)."""
    inertias = inertias or [None] * len(lengths)
    parts = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base_link"/>']
    parent, offset = 'base_link', 0.0
    for k, (length, mass, izz) in enumerate(zip(lengths, masses, inertias), start=1):
        izz = mass * length * length / 12.0 if izz is None else izz
        parts += [
            f'  <joint name="joint{k}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{k}"/>',
            f'    <origin xyz="{offset!r} 0 0" rpy="0 0 0"/>',
            '    <axis xyz="0 0 1"/>',
            '    <limit lower="-10000" upper="10000" effort="50" velocity="1000"/>',
            '  </joint>',
            f'  <link name="link{k}">',
            '    <inertial>',
            f'      <origin xyz="{length / 2.0!r} 0 0" rpy="0 0 0"/>',
            f'      <mass value="{mass!r}"/>',
            f'      <inertia ixx="{1e-9 * izz!r}" ixy="0" ixz="0" iyy="{izz!r}" iyz="0" '
            f'izz="{izz!r}"/>',
            '    </inertial>',
            '    <visual>',
            f'      <origin xyz="{length / 2.0!r} 0 0" rpy="0 1.5707963267948966 0"/>',
            f'      <geometry><cylinder radius="0.02" length="{length!r}"/></geometry>',
            '    </visual>',
            '  </link>',
        ]
        parent, offset = f'link{k}', float(length)
    parts += [
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        '    <child link="tip"/>',
        f'    <origin xyz="{offset!r} 0 0" rpy="0 0 0"/>',
        '  </joint>',
        '  <link name="tip"/>',
        '</robot>',
    ]
    return '\n'.join(parts) + '\n'


def _floats(text: str | None, default) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.array(default, dtype=float)


def lock_joints(xml: str, names, positions) -> str:
    """Return the URDF with the joints ``names`` fixed at ``positions`` [rad or m]."""
    names = list(names)
    if not names:
        return xml
    root = ET.fromstring(xml)
    joints = {j.get('name'): j for j in root.findall('joint')}  # not a transmission's <joint>
    for name, x in zip(names, positions):
        joint = joints[name]
        origin = joint.find('origin')
        if origin is None:
            origin = ET.SubElement(joint, 'origin')
        xyz = _floats(origin.get('xyz'), [0.0, 0.0, 0.0])
        R = pin.rpy.rpyToMatrix(*_floats(origin.get('rpy'), [0.0, 0.0, 0.0]))
        axis_el = joint.find('axis')
        axis = _floats(axis_el.get('xyz') if axis_el is not None else None, [1.0, 0.0, 0.0])
        axis = axis / np.linalg.norm(axis)
        if joint.get('type') == 'prismatic':
            xyz = xyz + R @ axis * float(x)
        else:
            R = R @ pin.exp3(axis * float(x))
        origin.set('xyz', ' '.join(repr(float(v)) for v in xyz))
        origin.set('rpy', ' '.join(repr(float(v)) for v in pin.rpy.matrixToRpy(R)))
        joint.set('type', 'fixed')
        for tag in ('axis', 'limit', 'dynamics', 'safety_controller', 'calibration', 'mimic'):
            for el in joint.findall(tag):
                joint.remove(el)
    return ET.tostring(root, encoding='unicode')


def refuse_mimic(xml: str, what: str, locked_joints) -> None:
    """
    Refuse a <mimic> joint that is not locked, naming it.

    A mimic joint moves with another (an equality constraint); Pinocchio 4.1's URDF parser builds
    it as one more free joint, so the sim, the controller and the viewer would each drive a joint
    the robot does not have (a 2-DOF arm with a mimicking finger reported 3 DOF).
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return  # Pinocchio read it; what it cannot parse here has no mimic to find
    for joint in root.iter('joint'):
        mimic = joint.find('mimic')
        name = joint.get('name')
        if mimic is not None and name not in set(locked_joints):
            raise ValueError(
                f"{what}: joint '{name}' mimics '{mimic.get('joint')}' (<mimic>): its motion is "
                'bound to another joint, which this package does not model; lock it '
                '(model.locked_joints) or remove the tag'
            )


def reduced_model(model: pin.Model, names, positions) -> pin.Model:
    """Return the model with the joints ``names`` fixed at ``positions`` (default 0 each)."""
    names = list(names)
    if not names:
        if positions is not None and len(positions):
            raise ValueError('model.locked_positions given without model.locked_joints')
        return model
    positions = [0.0] * len(names) if positions is None or not len(positions) else list(positions)
    if len(positions) != len(names):
        raise ValueError(
            f'model.locked_positions has {len(positions)} entries for {len(names)} locked joints'
        )
    unknown = [j for j in names if not model.existJointName(j)]
    if unknown:
        raise ValueError(
            f'model.locked_joints {unknown} are not in the model; its joints: '
            f'{[model.names[i] for i in range(1, model.njoints)]}'
        )
    q_ref = pin.neutral(model)
    ids = []
    for name, x in zip(names, positions):
        jid = model.getJointId(name)
        if model.joints[jid].nq != 1 or not math.isfinite(float(x)):
            raise ValueError(f"locked joint '{name}' must be single-DOF at a finite position")
        q_ref[model.joints[jid].idx_q] = float(x)
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref)
