"""The Viser scene: plot ranges, the legend, and new runs without node warnings."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

from server.scene import C_EST, C_REF, C_TRUE, MIN_SPAN, legend_html, timeline_end, y_range
from server.session import Session
from tests.server.conftest import s3_noisy, wait_for


def test_y_range_fixed_only_for_near_constant_data():
    assert y_range(0.0, 30.0, 2.0) is None  # real variation: the plot scales itself
    lo, hi = y_range(6.7 - 1e-9, 6.7 + 1e-9, 0.5)  # ROP constant to float noise
    assert lo < 6.7 < hi and hi - lo == pytest.approx(1.0)
    lo, hi = y_range(29.9995, 30.0005, 2.0)  # WOB within a millinewton: whole newtons shown
    assert (lo, hi) == (28.0, 32.0)
    assert y_range(0.0, 0.0, 1.0) == (-1.0, 1.0)
    assert y_range(float("nan"), 1.0, 1.0) is None


def test_y_range_holds_the_data_and_stays_put_while_the_value_hovers():
    rng = np.random.default_rng(3)
    for span in MIN_SPAN.values():
        for c in rng.uniform(-100, 100, 200):
            a, b = sorted(c + rng.uniform(-0.49, 0.49, 2) * span)
            lo, hi = y_range(a, b, span)
            assert lo <= a and b <= hi
    ranges = {y_range(30.0 + d, 30.0 + d + 0.01, 2.0) for d in np.linspace(-0.2, 0.2, 41)}
    assert ranges == {(28.0, 32.0)}


def test_timeline_end_is_ahead_of_the_run():
    assert timeline_end(0.0) == 60.0
    assert timeline_end(59.9) == 60.0
    assert timeline_end(60.0) == 120.0
    assert timeline_end(781.0) == 960.0


def test_legend_names_the_lines_in_their_colours():
    html = legend_html()
    for rgb, word in ((C_TRUE, "true"), (C_EST, "estimated"), (C_REF, "reference")):
        assert f"rgb{tuple(rgb)}" in html
        assert word in html


def test_new_runs_remove_nodes_without_warnings_and_plots_follow_the_run():
    import viser

    from server.scene import Scene

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = Session(s3_noisy(), speed=100.0)
    scene = Scene(srv, s)
    s.attach_scene(scene)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s.start()
        try:
            wait_for(lambda: s.twin.t > 130.0, timeout=60, what="the run past 130 s")
            wait_for(
                lambda: scene.p_modes.scales["x"]["range"] == (0.0, 240.0),
                timeout=10,
                what="the timeline's x range doubled to 240 s",
            )
            assert s.call("speed", speed=20.0).ok
            for _ in range(2):  # two new runs: every static node and BHA part removed again
                res = s.rebuild(scenario=s.sc, what="reset")
                res = res if hasattr(res, "ok") else res.result(60)
                assert res.ok, res.message
            wait_for(lambda: s.twin.t > 1.0, timeout=30, what="the new run stepping")
            time.sleep(0.5)
        finally:
            s.stop()
            srv.stop()
    removed = [str(w.message) for w in caught if "removed" in str(w.message)]
    assert not removed, removed
    assert s.scene_errors == 0
    # the timeline's x range went back to the first minute for the new run, and covers it
    shown = scene.p_modes.data[0]
    assert 1.0 < shown[-1] < 60.0
    assert scene.p_modes.scales["x"]["range"] == (0.0, 60.0)
