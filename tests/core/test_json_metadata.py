"""Metadata JSON: dataclasses (a camera's body boxes) are structured, not Python object text."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from anticipation._json import jsonable
from anticipation.explore._protocol_base import describe
from anticipation.world.omnicam import BodyBox


@dataclass(frozen=True)
class _Part:
    name: str
    size: tuple[float, float]
    weights: np.ndarray


def test_dataclasses_become_dicts_of_their_fields_recursively():
    value = {"parts": [_Part("a", (1.0, 2.0), np.arange(2))], 3: np.float32(0.5)}
    assert jsonable(value) == {
        "parts": [{"name": "a", "size": [1.0, 2.0], "weights": [0, 1]}],
        "3": 0.5,
    }


def test_a_camera_description_holds_its_body_boxes_as_json_objects():
    class Camera:
        def __init__(self):
            self.body = (BodyBox((0.0, 0.1), (-0.1, 0.1), (0.0, 0.2), (10, 20, 30)),)
            self.height_m = 0.5

    text = json.dumps(describe(Camera()))
    (box,) = json.loads(text)["body"]
    assert box == {"x": [0.0, 0.1], "y": [-0.1, 0.1], "z": [0.0, 0.2], "rgb": [10, 20, 30]}
    assert "BodyBox(" not in text


def test_a_class_itself_is_not_taken_for_an_instance():
    assert jsonable(_Part).startswith("<class ")
