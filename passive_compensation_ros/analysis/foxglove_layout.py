"""
The Foxglove layout of a run (foxglove/passive_compensation.json), made from the energy fields.

Foxglove's "Import from file" format (configById, layout): a 3-D panel with the robot from
/robot_description, /tf and the controller's markers; beside it, plots of the energy message's
fields, addressed by index (``/passive_controller/energy.data[i]``), so the layout is made from
ENERGY_FIELDS and a test checks the committed file against it.

    python -m passive_compensation_ros.analysis.foxglove_layout \
        > foxglove/passive_compensation.json
"""

from __future__ import annotations

import json

ENERGY = '/passive_controller/energy'
#: (panel id, title, [(field, colour)]): the plots, top to bottom.
PLOTS = (
    ('Plot!energies', 'energies [J] (controller model)',
     [('kinetic', '#222222'), ('potential', '#2ca02c'), ('total', '#d62728')]),
    ('Plot!power', 'power [W]: <τ|q̇> and <τ_a|q̇> (eq. 12: zero)',
     [('power', '#1f77b4'), ('power_a', '#ff7f0e')]),
    ('Plot!beta', 'β against β₀(q) (eq. 13: Theorem 2 needs β > β₀)',
     [('beta', '#1f77b4'), ('beta0', '#9467bd')]),
    ('Plot!distance', 'tip to the curve or target [m]', [('distance', '#17becf')]),
)


def _plot(title: str, series, fields) -> dict:
    return {
        'paths': [{'value': f'{ENERGY}.data[{fields.index(name)}]', 'label': name,
                   'color': colour, 'enabled': True, 'timestampMethod': 'receiveTime'}
                  for name, colour in series],
        'foxglovePanelTitle': title,
        'showLegend': True, 'legendDisplay': 'floating', 'showXAxisLabels': True,
        'showYAxisLabels': True, 'isSynced': True, 'xAxisVal': 'timestamp',
    }


def layout(fields) -> dict:
    """Return the layout for an energy message whose fields are ``fields`` (in order)."""
    three_d = {
        'layers': {
            'grid': {'layerId': 'foxglove.Grid', 'instanceId': 'grid', 'label': 'Grid',
                     'visible': True, 'size': 4, 'divisions': 40, 'lineWidth': 1,
                     'color': '#80808060', 'position': [0, 0, 0], 'rotation': [0, 0, 0],
                     'order': 1},
            'urdf': {'layerId': 'foxglove.Urdf', 'instanceId': 'urdf', 'label': 'Robot',
                     'visible': True, 'sourceType': 'topic', 'topic': '/robot_description',
                     'displayMode': 'visual', 'order': 2},
        },
        'topics': {
            '/passive_controller/markers': {'visible': True},
            '/robot_description': {'visible': False},
        },
        'cameraState': {'perspective': True, 'distance': 4.0, 'phi': 50, 'thetaOffset': 30,
                        'fovy': 45, 'near': 0.01, 'far': 100, 'target': [0, 0, 0.3],
                        'targetOffset': [0, 0, 0], 'targetOrientation': [0, 0, 0, 1]},
        'followMode': 'follow-none',
        'scene': {'transforms': {'showLabel': False, 'axisScale': 0.3}},
        'transforms': {}, 'publish': {'type': 'point'}, 'imageMode': {},
    }
    config = {'3D!robot': three_d}
    config.update({pid: _plot(title, series, list(fields)) for pid, title, series in PLOTS})
    column = PLOTS[-1][0]
    for k, (pid, _, _) in enumerate(reversed(PLOTS[:-1]), start=2):  # equal heights
        column = {'direction': 'column', 'first': pid, 'second': column,
                  'splitPercentage': round(100 / k, 2)}
    return {
        'configById': config, 'globalVariables': {}, 'userNodes': {},
        'playbackConfig': {'speed': 1},
        'layout': {'direction': 'row', 'first': '3D!robot', 'second': column,
                   'splitPercentage': 55},
    }


def main() -> int:
    from ..control.energy_record import ENERGY_FIELDS

    print(json.dumps(layout(ENERGY_FIELDS), indent=1, ensure_ascii=False))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
