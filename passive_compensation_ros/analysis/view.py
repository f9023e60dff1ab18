"""
The robot in a browser (ROS-free): a live 3-D view, and a run replayed as one HTML file.

The viewer is MeshCat, through Pinocchio's own MeshcatVisualizer: it reads the URDF's visual (or
collision) meshes with the package:// resolution the model already uses, and places them from
the same Pinocchio kinematics as the controller. MeshCat was picked over viser and rerun because
it alone writes a replay as *one* self-contained HTML file (three.js, the meshes and a keyframed
animation inline; its own panel has play, pause, reset and a time slider) that opens offline in
any browser. viser's and rerun's replays need their viewer application served beside the data.

The replay is built without a MeshCat server: a CommandLog stands in for the server's window and
keeps the commands (msgpack, as the server would forward them); ``replay_html`` writes them into
the page after MeshCat's viewer script, in order. The live view (``Scene(..., window=None)``)
starts MeshCat's own server and prints its address.

What is drawn: the robot; the desired curve (a TaskCurveField) or the tip's place at the
potential's minimum q* (a PotentialField); the tip; the tip's trail (in the replay it grows as the
run plays).
"""

from __future__ import annotations

import base64
import html
import math
import os

import meshcat
from meshcat import geometry as g
from meshcat.animation import Animation
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer
import umsgpack

from ..fields.geometry import desired_geometry
from ..model.resources import share_directories
from ..model.robot import RobotModel

#: Replay frames per second of run time, and trail segments (each appears at its start time).
FPS = 30.0
TRAIL_SEGMENTS = 120
#: ``meshes: auto`` uses the visual meshes unless their files hold more than this many bytes, then
#: the collision meshes (Panda: 11 MB of visual .dae, a 16 MB page; 0.14 MB of .stl, 2.5 MB), so
#: that a replay can be mailed.
AUTO_VISUAL_LIMIT = 8_000_000
ROBOT, CURVE, TIP, TRAIL, FLOOR, BOXES = 'robot', 'desired', 'tip', 'trail', 'floor', 'boxes'
#: three.js colours (0xRRGGBB), the figures' palette.
GREEN, BLUE, RED, GREY = 0x2CA02C, 0x1F77B4, 0xD62728, 0x8C8C8C


class CommandLog:
    """A MeshCat window without a server: keeps each command, packed as the server receives it."""

    def __init__(self):
        self.commands: list = []

    def send(self, command) -> None:
        self.commands.append(umsgpack.packb(command.lower()))


class Scene:
    """
    The robot of a RobotModel in MeshCat, with what the field draws.

    ``window`` is where the commands go: a CommandLog (the replay, tests) or None (a live MeshCat
    server is started; ``url`` is its address). ``meshes`` is 'visual', 'collision' or 'auto'.
    """

    def __init__(self, model: RobotModel, field=None, *, meshes: str = 'auto', window=None):
        if meshes not in ('auto', 'visual', 'collision'):
            raise ValueError(f"meshes must be 'auto', 'visual' or 'collision', not {meshes!r}")
        self.model = model
        xml = model.urdf()
        # The view's own Pinocchio model of the URDF text (locked joints fixed): its joints are
        # the model's, looked up by name, so its q can be filled from the model's.
        self.vmodel = pin.buildModelFromXML(xml)
        self._index = self._joint_index(model, self.vmodel)
        self.window = window if window is not None else meshcat.Visualizer().window
        self.vis = meshcat.Visualizer(window=self.window)
        self.viz, self.meshes = self._load(xml, meshes)
        self.url = getattr(self.window, 'web_url', None)
        self._draw_field(field)
        self.vis[TIP].set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=RED))
        self.frame_camera()

    @staticmethod
    def _joint_index(model: RobotModel, vmodel: pin.Model) -> list:
        names = list(model.model.names)[1:]
        index = []
        for jid in range(1, vmodel.njoints):
            name = vmodel.names[jid]
            if vmodel.joints[jid].nq != 1 or name not in names:
                raise ValueError(f'the URDF joint {name!r} is not one of the model joints {names}')
            index.append(model.model.joints[names.index(name) + 1].idx_q)
        return index

    def _load(self, xml: str, meshes: str):
        dirs = sorted({os.path.dirname(d) for d in _package_shares(xml)})

        def geometry(kind):
            gtype = pin.GeometryType.VISUAL if kind == 'visual' else pin.GeometryType.COLLISION
            return pin.buildGeomFromUrdfString(self.vmodel, xml, gtype, package_dirs=dirs)

        kind = 'collision' if meshes == 'collision' else 'visual'
        geom = geometry(kind)
        if meshes == 'auto' and _mesh_bytes(geom) > AUTO_VISUAL_LIMIT:
            kind, geom = 'collision', geometry('collision')
        viz = MeshcatVisualizer(self.vmodel, None, geom)
        viz.initViewer(viewer=self.vis)
        viz.loadViewerModel(rootNodeName=ROBOT)
        return viz, kind

    def _draw_field(self, field) -> None:
        if field is not None:
            self.draw_desired(*desired_geometry(field, self.model))

    def draw_desired(self, kind: str, points) -> None:
        """Draw ('curve', points), ('target', [x]) or ('none', ...), as desired_geometry gives."""
        if kind == 'curve' and len(points) > 1:
            self.vis[CURVE].set_object(_line(points, GREEN))
            self.vis[CURVE].set_transform(np.eye(4))
        elif kind == 'target' and len(points):
            self.vis[CURVE].set_object(g.Sphere(0.02), g.MeshLambertMaterial(color=GREEN))
            self.vis[CURVE].set_transform(_translation(points[0]))
        else:
            self.vis[CURVE].delete()

    def draw_boxes(self, centers, sizes) -> None:
        """Draw the environment's boxes (centres and half sizes, base frame)."""
        for k, (c, h) in enumerate(zip(np.reshape(centers, (-1, 3)), np.reshape(sizes, (-1, 3)))):
            self.vis[f'{BOXES}/{k}'].set_object(
                g.Box((2.0 * np.asarray(h)).tolist()),
                g.MeshLambertMaterial(color=GREY, opacity=0.3, transparent=True))
            self.vis[f'{BOXES}/{k}'].set_transform(_translation(c))

    def draw_trail(self, points) -> None:
        """Draw the tip's trail (the live view: one line, redrawn)."""
        self.vis[TRAIL].set_object(_line(points, BLUE))

    def q_view(self, q) -> np.ndarray:
        """Return the view model's configuration for the model's q."""
        return np.asarray(q, dtype=float)[self._index]

    def frame_camera(self, points=None) -> None:
        """Aim MeshCat's orbit camera at the points (default: the arm at q = 0), from one side."""
        if points is None or not len(points):
            points = self.model.link_positions(np.zeros(self.model.n))
        pts = np.vstack([np.zeros((1, 3)), np.asarray(points, dtype=float)])  # with the base
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, size = 0.5 * (lo + hi), max(float(np.max(hi - lo)), 0.3)
        planar = float(hi[2] - lo[2]) < 1e-6 * size
        # Offset from the centre in the world (z up): from above for a planar arm, else from
        # the front right, a little above. MeshCat's camera sits in a frame turned +90 deg about
        # x (three.js is y-up): world (a, b, c) is (a, c, -b) there.
        # 75 deg of view: about 1.0 size away fits the whole size in the picture.
        a, b, c = (0.0, -0.3 * size, 1.0 * size) if planar else (1.2 * size, 0.9 * size,
                                                                 0.6 * size)
        # MeshCat's orbit camera turns about the scene's origin (0.3.2 cannot move its target):
        # the scene and the axes move by -centre instead. A floor grid of the reach's size, at
        # the base (MeshCat's own 20 m grid is hidden: at an arm's scale it is mostly horizon).
        for node in ('/meshcat', '/Axes'):
            self.vis[node].set_transform(_translation(-centre))
        self.vis['/Grid'].set_property('visible', False)
        self.vis[FLOOR].set_object(_floor(centre, size))
        self.vis['/Cameras/default/rotated/<object>'].set_property('position', [a, c, -b])

    def show(self, q) -> np.ndarray:
        """Place the robot and the tip at q (the live view); return the tip position."""
        qv = self.q_view(q)
        self.viz.display(qv)
        x = self.model.tip_position(np.asarray(q, dtype=float))
        self.vis[TIP].set_transform(_translation(x))
        return x

    def animate(self, t, q, fps: float = FPS, play: bool = True) -> np.ndarray:
        """
        Send a keyframed animation of the states (t [s], q rows) at ``fps``; return frame times.

        The robot, the tip and the trail's segments are keyframed at the frames; MeshCat plays
        them once (play, pause, reset and a time slider in its Animations panel).
        """
        t = np.asarray(t, dtype=float) - float(t[0])
        q = np.asarray(q, dtype=float)
        frames = np.arange(0.0, t[-1] + 0.5 / fps, 1.0 / fps)
        rows = np.minimum(np.searchsorted(t, frames), len(t) - 1)
        tips = np.array([self.model.tip_position(q[i]) for i in rows])
        anim = Animation(default_framerate=fps)
        viewer = self.viz.viewer
        try:
            for k, i in enumerate(rows):
                with anim.at_frame(viewer, k) as frame:
                    # MeshcatVisualizer places the meshes through its ``viewer``: given the
                    # frame's, the placements become keyframes instead of live transforms.
                    self.viz.viewer = frame
                    self.viz.display(self.q_view(q[i]))
                    frame[TIP].set_transform(_translation(tips[k]))
        finally:
            self.viz.viewer = viewer
        self._trail(anim, tips)
        self.frame_camera(np.vstack([self.model.link_positions(q[i]) for i in rows[::3]]))
        self.vis.set_animation(anim, play=play, repetitions=1)
        return frames

    def _trail(self, anim: Animation, tips: np.ndarray) -> None:
        """Cut the tip path into segments, each hidden until the frame it starts at."""
        cuts = np.unique(np.linspace(0, len(tips) - 1, TRAIL_SEGMENTS + 1).astype(int))
        for s, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])):
            path = f'{TRAIL}/{s:03d}'
            self.vis[path].set_object(_line(tips[a: b + 1], BLUE))
            with anim.at_frame(self.vis, 0) as frame:
                frame[path].set_property('visible', 'boolean', bool(a == 0))
            if a:
                with anim.at_frame(self.vis, int(a)) as frame:
                    frame[path].set_property('visible', 'boolean', True)


def _package_shares(xml: str) -> list:
    """Return the share folders of the packages the URDF's package:// meshes name."""
    out, start = [], 0
    while (i := xml.find('package://', start)) >= 0:
        start = i + len('package://')
        pkg = xml[start: xml.find('/', start)]
        out += [d for d in share_directories(pkg) if d not in out]
    return out


def _mesh_bytes(geom: pin.GeometryModel) -> int:
    files = {o.meshPath for o in geom.geometryObjects if o.meshPath and os.path.isfile(o.meshPath)}
    return sum(os.path.getsize(f) for f in files)


def _translation(x) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(x, dtype=float)[:3]
    return T


def _floor(centre, size: float) -> g.LineSegments:
    """Grid lines on z = 0 around the centre: 10 cm apart (1 m beyond 4 m), 1.5 sizes wide."""
    step = 0.1 if size < 4.0 else 1.0
    half = step * math.ceil(0.75 * size / step)
    ticks = np.arange(-half, half + 0.5 * step, step)
    cx, cy = (step * np.round(np.asarray(centre[:2]) / step)).tolist()
    ends = []
    for u in ticks:
        ends += [(cx + u, cy - half, 0.0), (cx + u, cy + half, 0.0),
                 (cx - half, cy + u, 0.0), (cx + half, cy + u, 0.0)]
    pts = np.array(ends, dtype=np.float32).T
    return g.LineSegments(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x9A9A9A))


def _line(points, color: int) -> g.Line:
    pts = np.asarray(points, dtype=np.float32).T  # MeshCat wants 3 x N
    return g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=color, linewidth=2))


PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
#caption {{position: absolute; left: 8px; bottom: 8px; font: 13px sans-serif; color: #222;
background: rgba(255, 255, 255, 0.8); padding: 4px 8px; border-radius: 4px;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="caption">{caption}</div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [
{commands}
];
for (const c of commands) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(c), (ch) => ch.charCodeAt(0)));
}}
</script>
</body>
</html>
"""


def page(log: CommandLog, title: str, caption: str = '') -> str:
    """Return the self-contained HTML of a CommandLog: MeshCat's viewer and the commands."""
    js = os.path.join(os.path.dirname(meshcat.__file__), 'viewer', 'dist', 'main.min.js')
    with open(js, encoding='utf-8') as f:
        viewer_js = f.read()
    commands = ',\n'.join(f'"{base64.b64encode(c).decode("ascii")}"' for c in log.commands)
    return PAGE.format(title=html.escape(title, quote=False),
                       caption=html.escape(caption, quote=False), viewer_js=viewer_js,
                       commands=commands)


def replay_html(run, path: str, *, meshes: str = 'auto', fps: float = FPS,
                caption: str = '') -> dict:
    """
    Write the HTML replay of a recorded run (runs.Run) to ``path``; return what it holds.

    The robot is the plant's model as recorded, driven by its true states; the field drawn is the
    controller's at the start.
    """
    t, q, _, _, _ = run.true_states()
    if len(t) < 2:
        raise ValueError(f'{run.path} has fewer than two states to replay')
    model = run.plant_model()
    try:
        field = run.controller(model).field
    except (ValueError, KeyError):  # a run without a controller of ours: the robot alone
        field = None
    scene = Scene(model, field, meshes=meshes, window=CommandLog())
    sim = run.parameters.get('robot_sim', {})
    if sim.get('environment.box_center'):
        scene.draw_boxes(sim['environment.box_center'], sim['environment.box_size'])
    frames = scene.animate(t, q, fps=fps)
    text = page(scene.window, os.path.basename(run.path), caption)
    with open(path, 'w', encoding='utf-8') as f:
        f.write(text)
    return {'path': path, 'frames': len(frames), 'duration': float(t[-1] - t[0]),
            'meshes': scene.meshes, 'bytes': len(text.encode('utf-8')), 'fps': fps}
