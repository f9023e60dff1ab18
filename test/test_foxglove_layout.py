"""foxglove/passive_compensation.json: made from the energy fields, and it fits a recording."""

import json
import re

from conftest import ROOT
from passive_compensation_ros.analysis import foxglove_layout
from passive_compensation_ros.recording import runs

FILE = ROOT / 'foxglove' / 'passive_compensation.json'


def test_the_committed_layout_is_the_generated_one():
    from passive_compensation_ros.control.energy_record import ENERGY_FIELDS

    assert json.loads(FILE.read_text()) == foxglove_layout.layout(ENERGY_FIELDS), (
        'stale: python -m passive_compensation_ros.analysis.foxglove_layout > foxglove/'
        'passive_compensation.json'
    )


def test_every_panel_reads_a_recorded_topic_and_field(fig6_recording):
    """Each plot's data[i] is, in the recording's own label list, the field the plot names."""
    run = runs.load(str(fig6_recording[0]))
    layout = json.loads(FILE.read_text())
    labels = run.messages[foxglove_layout.ENERGY][0][1].layout.dim[0].label.split(',')
    plots = [c for pid, c in layout['configById'].items() if pid.startswith('Plot!')]
    assert len(plots) == 4
    for plot in plots:
        for series in plot['paths']:
            topic, index = re.fullmatch(r'(/[\w/]+)\.data\[(\d+)\]', series['value']).groups()
            assert topic in run.messages and labels[int(index)] == series['label']
    three_d = layout['configById']['3D!robot']
    urdf = three_d['layers']['urdf']
    assert run.types[urdf['topic']] == 'std_msgs/msg/String'
    for topic in three_d['topics']:
        assert topic in run.messages, topic
    assert run.types['/tf'] == 'tf2_msgs/msg/TFMessage'  # the 3-D panel places the links by it
