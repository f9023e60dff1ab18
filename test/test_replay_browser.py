"""
The HTML replay in a real browser: headless Chromium (Debian's package), driven by Playwright.

Skipped, with the reason, where Chromium or Playwright is missing; to run it on Debian/Ubuntu:
``sudo apt-get install chromium`` (the venv has Playwright), then ``make test``.
"""

import io
import os
import shutil

from conftest import ROOT
import numpy as np
from passive_compensation_ros.analysis import plot_run
from passive_compensation_ros.studies import run_scenario
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CHROMIUM = shutil.which('chromium') or shutil.which('chromium-browser') or '/usr/bin/chromium'
#: As the machine's probe starts it: no sandbox (root in CI), no GPU (SwiftShader renders WebGL),
#: and no background connections (a closed network refuses them, many at a time).
FLAGS = ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync']

#: Three frames, so that a change of the scene is on the screen before the next screenshot.
FRAMES = 'new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => '\
         'requestAnimationFrame(r))))'

#: Screen positions of the robot's meshes: their frames' origins, projected by the page's camera.
PROJECT = """() => {
  const w = viewer.renderer.domElement.clientWidth, h = viewer.renderer.domElement.clientHeight;
  const group = viewer.scene_tree.find(['meshcat', 'robot', 'visuals']).object;
  group.updateMatrixWorld(true);
  const out = [];
  group.traverse((o) => {
    if (!o.isMesh) return;
    const v = viewer.camera.position.clone();
    o.getWorldPosition(v);
    v.project(viewer.camera);
    out.push([(v.x + 1) / 2 * w, (1 - v.y) / 2 * h]);
  });
  return out;
}"""


def _browser(p):
    if not os.path.exists(CHROMIUM):
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    return p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)


def _pixels(page):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert('RGB'), dtype=int)


@pytest.mark.parametrize('scenario, duration', [('fig6_lines', 2.0), ('panda_circle', 1.0)])
def test_the_html_replay_plays_and_shows_the_robot(tmp_path, scenario, duration):
    """
    The replay of a recorded run: no console error, the time advances, the robot is on the screen.

    The robot check: one screenshot with the robot, one with it hidden, at the same time of the
    run; every mesh whose frame origin the camera sees must change pixels within 6 px of where
    the page's camera projects that origin (a blank or misplaced robot fails; 6 px leaves room for
    a frame origin on a mesh's edge, as at the two-link arm's 2 cm thin links).
    """
    sync_playwright = pytest.importorskip(
        'playwright.sync_api', reason='needs playwright (requirements.txt)').sync_playwright
    run_scenario.run(str(ROOT / 'config' / f'{scenario}.yaml'), str(tmp_path), duration=duration,
                     domain_id=int(os.environ['ROS_DOMAIN_ID']), quiet=True, figures=False)
    html = tmp_path / 'replay.html'
    assert plot_run.main([str(tmp_path / 'run.mcap'), '--html', str(html), '--no-figures']) == 0
    with sync_playwright() as p:
        browser = _browser(p)
        try:
            page = browser.new_page(viewport={'width': 800, 'height': 600})
            errors = []
            page.on('console', lambda m: errors.append(m.text) if m.type == 'error' else None)
            page.on('pageerror', lambda e: errors.append(str(e)))
            page.goto(html.as_uri())
            page.wait_for_function('window.viewer && viewer.animator.duration > 0',
                                   timeout=60_000)
            assert page.evaluate('viewer.animator.duration') == pytest.approx(duration, abs=0.05)
            # It plays: from the start, at a fifth of the speed (a slow page may load after the
            # 1 s run has played out), the animation's clock moves on by itself.
            t0 = page.evaluate('viewer.animator.reset(); viewer.animator.mixer.timeScale = 0.2; '
                               'viewer.animator.play(); viewer.animator.time')
            page.wait_for_function(f'viewer.animator.time > {t0} + 0.02', timeout=30_000)
            page.evaluate(f'viewer.animator.pause(); viewer.animator.seek({duration / 2})')
            page.evaluate(FRAMES)
            shown = _pixels(page)
            page.evaluate("viewer.set_property(['meshcat', 'robot'], 'visible', false); "
                          'viewer.set_dirty()')
            page.evaluate(FRAMES)
            hidden = _pixels(page)
            points = page.evaluate(PROJECT)
        finally:
            browser.close()
    assert not errors, errors
    changed = np.abs(shown - hidden).max(axis=2) > 30
    assert changed.sum() > 200  # the robot covers more than a few pixels
    h, w = changed.shape
    seen = [(x, y) for x, y in points if 6 <= x < w - 6 and 6 <= y < h - 6]
    assert len(seen) >= 2, points
    for x, y in seen:
        x, y = int(round(x)), int(round(y))
        assert changed[y - 6: y + 7, x - 6: x + 7].any(), (x, y)
