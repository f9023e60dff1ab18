"""
A scenario's live_path section: a path run_scenario publishes on the controller's ~/path mid-run.

Not a node: ``at`` the run's time [s], ``points`` x, y, z of each waypoint [m], ``frame_id`` ('' =
the model's base frame). It goes out once as a nav_msgs/Path, as a planner would send it; the
controller takes it at the next sample after it arrives (as from any live topic, which sample
that is is not fixed: the run is lockstep otherwise).
"""

from __future__ import annotations

from ..params import build, scenario

SECTION = 'live_path'


def check(section) -> str | None:
    """Say what is wrong with a scenario's live_path section, or None."""
    if section is None:
        return None
    unknown = sorted(set(section) - {'at', 'points', 'frame_id'})
    at, pts = section.get('at'), section.get('points')
    if unknown:
        return f'{SECTION}: unknown key(s) {unknown} (known: at, points, frame_id)'
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not at >= 0:
        return f'{SECTION}.at must be the time [s] of the run to publish it at, got {at!r}'
    if not (isinstance(pts, list) and len(pts) >= 6 and len(pts) % 3 == 0
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in pts)):
        return f'{SECTION}.points must be x, y, z of 2 or more waypoints, got {pts!r}'
    return None


def publisher(node, config, controller: str, ctl_p: dict):
    """Return the scenario's live_path publisher's tick(t), or None."""
    live = scenario.load(config).get(SECTION)
    return _publisher(node, live, controller, ctl_p) if live else None


def _publisher(node, section: dict, controller: str, ctl_p: dict):
    """Return tick(t): publishes the scenario's live_path on <controller>/path once t >= at."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from ..nodes.markers import base_frame

    pub = node.create_publisher(Path, f'{controller}/path', 1)
    msg = Path()
    pts = section['points']
    for x, y, z in zip(pts[::3], pts[1::3], pts[2::3]):
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = float(x), float(y), float(z)
        msg.poses.append(ps)
    msg.header.frame_id = section.get('frame_id') or base_frame(build.model(ctl_p))
    sent = []

    def tick(t: float) -> None:
        if not sent and t >= float(section['at']):
            sent.append(t)
            pub.publish(msg)

    return tick
