"""Scene-node helpers: polyline segments, and removal children first."""

from __future__ import annotations

import numpy as np

from server.scene_nodes import remove_all, segments


def test_segments_join_consecutive_points_as_float32():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    seg = segments(pts)
    assert seg.shape == (2, 2, 3) and seg.dtype == np.float32
    np.testing.assert_array_equal(seg[1], [[1, 0, 0], [1, 2, 0]])


def test_remove_all_goes_newest_first():
    order = []

    class Node:
        def __init__(self, name):
            self.name = name

        def remove(self):
            order.append(self.name)

    remove_all([Node("parent"), Node("parent/child")])
    assert order == ["parent/child", "parent"]
