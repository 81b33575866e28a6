"""Foxglove visualisation channels of a transition file: scan, robot pose and plan.

Encoded as JSON with JSON-Schema schemas named with Foxglove's standard names (``foxglove.
LaserScan``, ``foxglove.PoseInFrame``, ``foxglove.SceneUpdate``), which Foxglove Studio
recognises and draws in its 3D panel.  JSON was chosen over the protobuf encoding because it
needs no extra package (``protobuf``, ``foxglove-schemas-protobuf``, ``mcap-protobuf-support``)
and the learner never decodes these channels; the ranges are rounded to 1 mm (the simulated
laser's noise is 1 mm) so the chunks compress well.

Everything is drawn in one fixed frame, ``world`` (the BARN Gazebo frame, metres): the scan's
``pose`` field places the laser origin at the robot pose shifted by the laser mount offset, so
no transform tree is needed.  Timestamps are simulated time.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

FRAME = "world"
SCAN_TOPIC = "/scan"
POSE_TOPIC = "/robot/pose"
PLAN_TOPIC = "/plan"

LASER_START_ANGLE = -2.35619
LASER_END_ANGLE = 2.35619
"""Bearings of the first and last beam (REFERENCE, Jackal laser: 720 beams over 270 degrees)."""
LASER_OFFSET_X = -0.065
"""Default laser position ahead of the base centre (m) for the scan drawing: the ideal plant's
(adp.sim.jackal.laser_offset_x; writers pass their plant's)."""

_NUM = {"type": "number"}
_DEFS: dict[str, Any] = {
    "Timestamp": {
        "type": "object",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0},
        },
        "required": ["sec", "nsec"],
    },
    "Vector3": {
        "type": "object",
        "properties": {"x": _NUM, "y": _NUM, "z": _NUM},
        "required": ["x", "y", "z"],
    },
    "Quaternion": {
        "type": "object",
        "properties": {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM},
        "required": ["x", "y", "z", "w"],
    },
    "Pose": {
        "type": "object",
        "properties": {
            "position": {"$ref": "#/$defs/Vector3"},
            "orientation": {"$ref": "#/$defs/Quaternion"},
        },
        "required": ["position", "orientation"],
    },
    "Color": {
        "type": "object",
        "properties": {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM},
        "required": ["r", "g", "b", "a"],
    },
}


def _schema(title: str, properties: dict[str, Any], defs: tuple[str, ...]) -> bytes:
    doc = {
        "title": title,
        "type": "object",
        "properties": properties,
        "$defs": {k: _DEFS[k] for k in defs},
    }
    return json.dumps(doc).encode()


_LINE = {
    "type": "object",
    "properties": {
        "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": {"$ref": "#/$defs/Pose"},
        "thickness": _NUM,
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": {"$ref": "#/$defs/Vector3"}},
        "color": {"$ref": "#/$defs/Color"},
        "colors": {"type": "array", "items": {"$ref": "#/$defs/Color"}},
        "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}},
    },
}
_ENTITY = {
    "type": "object",
    "properties": {
        "timestamp": {"$ref": "#/$defs/Timestamp"},
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": {"$ref": "#/$defs/Timestamp"},
        "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": {"type": "object"}},
        "lines": {"type": "array", "items": _LINE},
        **{
            k: {"type": "array", "items": {"type": "object"}}
            for k in ("arrows", "cubes", "spheres", "cylinders", "triangles", "texts", "models")
        },
    },
}

SCHEMAS: dict[str, tuple[str, bytes]] = {
    SCAN_TOPIC: (
        "foxglove.LaserScan",
        _schema(
            "foxglove.LaserScan",
            {
                "timestamp": {"$ref": "#/$defs/Timestamp"},
                "frame_id": {"type": "string"},
                "pose": {"$ref": "#/$defs/Pose"},
                "start_angle": _NUM,
                "end_angle": _NUM,
                "ranges": {"type": "array", "items": _NUM},
                "intensities": {"type": "array", "items": _NUM},
            },
            ("Timestamp", "Vector3", "Quaternion", "Pose"),
        ),
    ),
    POSE_TOPIC: (
        "foxglove.PoseInFrame",
        _schema(
            "foxglove.PoseInFrame",
            {
                "timestamp": {"$ref": "#/$defs/Timestamp"},
                "frame_id": {"type": "string"},
                "pose": {"$ref": "#/$defs/Pose"},
            },
            ("Timestamp", "Vector3", "Quaternion", "Pose"),
        ),
    ),
    PLAN_TOPIC: (
        "foxglove.SceneUpdate",
        _schema(
            "foxglove.SceneUpdate",
            {
                "deletions": {"type": "array", "items": {"type": "object"}},
                "entities": {"type": "array", "items": _ENTITY},
            },
            ("Timestamp", "Vector3", "Quaternion", "Pose", "Color"),
        ),
    ),
}
"""topic -> (Foxglove schema name, JSON Schema document)."""


def stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def _pose(x: float, y: float, yaw: float) -> dict[str, Any]:
    return {
        "position": {"x": x, "y": y, "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
    }


def scan_message(
    t_ns: int,
    ranges: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    start_angle: float,
    end_angle: float,
    offset_x: float,
) -> bytes:
    """A foxglove.LaserScan in the world frame; non-finite ranges (no return) become 0."""
    r = np.round(np.nan_to_num(ranges.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0), 3)
    lx = x + offset_x * math.cos(yaw)
    ly = y + offset_x * math.sin(yaw)
    msg = {
        "timestamp": stamp(t_ns),
        "frame_id": FRAME,
        "pose": _pose(lx, ly, yaw),
        "start_angle": start_angle,
        "end_angle": end_angle,
        "ranges": r.tolist(),
        "intensities": [],
    }
    return json.dumps(msg, separators=(",", ":")).encode()


def pose_message(t_ns: int, x: float, y: float, yaw: float) -> bytes:
    msg = {"timestamp": stamp(t_ns), "frame_id": FRAME, "pose": _pose(x, y, yaw)}
    return json.dumps(msg, separators=(",", ":")).encode()


def plan_message(t_ns: int, plan_xy: np.ndarray) -> bytes:
    """A foxglove.SceneUpdate replacing entity ``plan`` with the plan as a green line strip."""
    pts = np.round(plan_xy.astype(np.float64), 4).tolist()
    line = {
        "type": 0,
        "pose": _pose(0.0, 0.0, 0.0),
        "thickness": 0.03,
        "scale_invariant": False,
        "points": [{"x": p[0], "y": p[1], "z": 0.05} for p in pts],
        "color": {"r": 0.1, "g": 0.8, "b": 0.2, "a": 1.0},
        "colors": [],
        "indices": [],
    }
    entity: dict[str, Any] = {
        "timestamp": stamp(t_ns),
        "frame_id": FRAME,
        "id": "plan",
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        "lines": [line],
    }
    for k in ("arrows", "cubes", "spheres", "cylinders", "triangles", "texts", "models"):
        entity[k] = []
    return json.dumps({"deletions": [], "entities": [entity]}, separators=(",", ":")).encode()


def pose_from_message(data: bytes) -> tuple[int, float, float, float]:
    """Inverse of :func:`pose_message`: (t_ns, x, y, yaw); KeyError/ValueError on bad data."""
    msg = json.loads(data)
    ts, pose = msg["timestamp"], msg["pose"]
    q = pose["orientation"]
    yaw = 2.0 * math.atan2(float(q["z"]), float(q["w"]))
    return (
        int(ts["sec"]) * 1_000_000_000 + int(ts["nsec"]),
        float(pose["position"]["x"]),
        float(pose["position"]["y"]),
        yaw,
    )


def plan_from_message(data: bytes) -> tuple[int, np.ndarray]:
    """Inverse of :func:`plan_message`: (t_ns, (m, 2) plan points) of entity ``plan``."""
    msg = json.loads(data)
    for entity in msg["entities"]:
        if entity["id"] == "plan" and entity["lines"]:
            ts = entity["timestamp"]
            pts = entity["lines"][0]["points"]
            xy = np.array([[float(p["x"]), float(p["y"])] for p in pts], dtype=np.float64)
            return int(ts["sec"]) * 1_000_000_000 + int(ts["nsec"]), xy.reshape(-1, 2)
    raise ValueError("SceneUpdate holds no 'plan' line entity")
