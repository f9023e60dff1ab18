"""
Where files come from (ROS-free): this package's share folder, package:// URIs, .msg definitions.

One lookup for all of them, in the order a ROS user expects: the ament index (a ROS install),
then AMENT_PREFIX_PATH's share folders, then what a venv has (the source tree for this package,
site-packages/cmeel.prefix for example-robot-data, the interpreter's prefix for the ROS wheels'
.msg files).
"""

from __future__ import annotations

import os
import site
import sys

PACKAGE = 'passive_compensation_ros'
#: The source tree's root (config/, urdf/, ... beside the Python package), for a venv install.
SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def share_directories(pkg: str) -> list:
    """Return the existing share folders of package ``pkg``, the ament index's first."""
    out = []
    try:
        from ament_index_python.packages import get_package_share_directory

        out.append(get_package_share_directory(pkg))
    except Exception:  # noqa: BLE001 - no ament index, or the package is not in it
        pass
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    sites = site.getsitepackages() + [site.getusersitepackages()]
    prefixes += [os.path.join(sp, 'cmeel.prefix') for sp in sites]
    out += [os.path.join(p, 'share', pkg) for p in prefixes]
    return [d for d in dict.fromkeys(out) if os.path.isdir(d)]


def share_path(relative: str) -> str:
    """
    Return the path of one of this package's files such as 'urdf/two_link.urdf'.

    In the installed share folder (ROS install), else in the source tree (venv).
    """
    if os.path.isabs(relative):
        return relative
    for share in share_directories(PACKAGE):
        p = os.path.join(share, relative)
        if os.path.exists(p):
            return p
    return os.path.join(SOURCE_ROOT, relative)


def resolve_urdf(uri: str) -> str:
    """
    Return the file of a URDF path or package://pkg/rest URI.

    package:// is looked up in the ament index (a ROS install), then in the share folders of
    AMENT_PREFIX_PATH and of Python's site-packages/cmeel.prefix (the venv's example-robot-data).
    """
    if not uri.startswith('package://'):
        if not os.path.isfile(uri):
            raise FileNotFoundError(f'URDF not found: {uri}')
        return uri
    pkg, _, rest = uri[len('package://'):].partition('/')
    tried = []
    for share in share_directories(pkg):
        candidate = os.path.join(share, rest)
        tried.append(candidate)
        if os.path.isfile(candidate):
            return candidate
    raise FileNotFoundError(
        f"URDF not found: {uri} (package '{pkg}' looked up in the ament index, "
        f'AMENT_PREFIX_PATH and site-packages/cmeel.prefix; tried {tried or "no share folder"})'
    )


def msg_share_directories() -> list:
    """
    Return where .msg files live.

    A ROS install's AMENT_PREFIX_PATH, then this interpreter's prefix (the PyPI wheels install
    share/<pkg>/msg/ there).
    """
    dirs = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    dirs += [sys.prefix, os.path.join(sys.prefix, 'local')]
    return [os.path.join(d, 'share') for d in dirs]
