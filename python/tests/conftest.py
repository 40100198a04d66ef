"""Shared fixtures: the repository's scenes, and a small scene built in code."""

import pathlib

import numpy as np
import pytest

import penumbra

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def teapot():
    """The shipped teapot scene at 64 x 48 pixels (written beside the test)."""
    return REPO / "scenes" / "teapot-grid.toml"


def floor_and_box():
    """A floor, a box above it and one tube light: the box's shadow has a penumbra."""
    v = np.array(
        [[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], dtype=np.float64
    )
    box_v = np.array(
        [[x, y, z] for z in (0.3, 0.9) for y in (-0.4, 0.4) for x in (-0.4, 0.4)],
        dtype=np.float64,
    )
    box_i = np.array(
        [
            [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6],
            [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7],
            [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],
        ]
    )
    return (
        penumbra.Camera(eye=(3.0, -4.0, 3.0), look_at=(0.0, 0.0, 0.3), width=48, height=36),
        [penumbra.Light(a=(-1.0, 0.0, 2.0), b=(1.0, 0.0, 2.0), intensity=3.0, emission="tube")],
        [
            penumbra.Mesh(v, np.array([[0, 1, 2], [0, 2, 3]]), albedo=(0.7, 0.7, 0.7)),
            penumbra.Mesh(box_v, box_i, albedo=(0.8, 0.3, 0.2)),
        ],
    )
