"""Scenario files: one YAML per scenario in the standard ``node_name: ros__parameters:`` form, usable
as ``--ros-args --params-file`` for each node. ROS-free (PyYAML only)."""

from __future__ import annotations

import os

import yaml


class ScenarioError(ValueError):
    pass


def load(path: str | os.PathLike) -> dict:
    """{node_name: {dotted.parameter.name: value}} from a params file."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ScenarioError(f"{path}: expected 'node_name: ros__parameters: ...' at the top level")
    out = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ScenarioError(f"{path}: '{node}' has no 'ros__parameters' section")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ScenarioError(f"{path}: '{node}.ros__parameters' must be a mapping")
        out[str(node).lstrip("/")] = flatten(params)
    return out


def flatten(tree: dict, prefix: str = "") -> dict:
    flat = {}
    for key, v in tree.items():
        name = f"{prefix}{key}"
        if isinstance(v, dict):
            flat.update(flatten(v, name + "."))
        else:
            flat[name] = v
    return flat
