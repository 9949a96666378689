"""The 3-D view's uncertainty ellipses: at each target's depth and at each survey station."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from server.scene_ellipses import (
    ELLIPSE_CHI2_95,
    UncertaintyView,
    ellipse_points,
    hit_label,
    sym3_cov,
)
from sim_core.config import load_scenario
from sim_core.twin import Twin
from tests.conftest import SCENARIOS


def test_ellipse_is_the_95_percent_contour_in_the_plane_of_its_normal():
    cov = np.diag([4e-6, 1e-6, 9e-6])  # σ 2, 1, 3 mm
    c = np.array([0.1, 0.0, 0.5])
    pts = ellipse_points(c, cov, normal_i=np.array([0.0, 0.0, 1.0]))  # horizontal plane
    assert np.allclose(pts[0], pts[-1])  # closed
    assert np.allclose(pts[:, 2], 0.5)  # the vertical σ is projected away
    r = np.linalg.norm(pts[:, :2] - c[:2], axis=1)
    k = math.sqrt(ELLIPSE_CHI2_95)
    assert r.max() == pytest.approx(k * 2e-3, rel=1e-3)  # along north
    assert r.min() == pytest.approx(k * 1e-3, rel=1e-2)  # along east
    # without a normal: the two largest axes (north and down here)
    pts = ellipse_points(c, cov)
    assert np.allclose(pts[:, 1], 0.0)
    assert np.linalg.norm(pts - c, axis=1).max() == pytest.approx(k * 3e-3, rel=1e-3)


def test_sym3_and_label():
    m = sym3_cov([1, 2, 3, 4, 5, 6])
    assert m[0, 1] == m[1, 0] == 4 and m[0, 2] == 5 and m[1, 2] == 6
    assert sym3_cov([]) is None and sym3_cov([1, 2, 3, 4, 5, math.nan]) is None
    assert hit_label(0.874, 0.52, (0.01905, 0.01)) == "P 87 % ≤ 19 mm · 52 % ≤ 10 mm"


@pytest.fixture(scope="module")
def surveyed_run():
    sc = load_scenario(SCENARIOS / "s3-competition-surveys.yaml")
    return Twin(sc, seed=3).run()


def test_a_run_draws_an_ellipse_at_every_target_and_survey_station(surveyed_run):
    import viser

    res = surveyed_run
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        view = UncertaintyView(srv)
        view.new_run(res.info)
        last = res.frames[-1]
        log = res.record.survey_log
        view.update(last, log)
        # one ellipse and probability label per target, centred on the forecast crossing
        assert sorted(view.targets) == [0, 1, 2]
        for h in last.hits:
            ellipse, label = view.targets[h.index]
            pts = np.asarray(ellipse.points).reshape(-1, 3)
            centre = np.array(h.crossing_i)
            cov = sym3_cov(h.crossing_cov_i)
            assert np.allclose(pts.mean(axis=0), centre, atol=1e-6)
            big = math.sqrt(ELLIPSE_CHI2_95 * np.linalg.eigvalsh(cov)[-1])
            assert np.linalg.norm(pts - centre, axis=1).max() == pytest.approx(big, rel=1e-3)
            assert f"{100 * h.probability:.0f} %" in label.text
            assert "≤ 19 mm" in label.text
        # one per definitive station with a position covariance, in the plane across the hole
        recs = [r for r in log.definitive() if r.position_cov_i is not None]
        assert len(recs) >= 10
        assert len(view.stations) == len(recs)
        for r, node in zip(recs, view.stations, strict=True):
            pts = np.asarray(node.points).reshape(-1, 3)
            assert np.allclose(pts.mean(axis=0), r.position_i, atol=1e-6)
            off = pts - np.array(r.position_i)
            # across the hole, to the float32 the scene sends (~5e-8 m at 0.8 m)
            assert np.abs(off @ r.station.tangent_i).max() < 1e-7 + 1e-3 * np.abs(off).max()
        # the deeper stations are less certain (the error model's errors add up)
        size = [
            np.linalg.norm(np.asarray(n.points).reshape(-1, 3) - r.position_i, axis=1).max()
            for r, n in zip(recs, view.stations, strict=True)
        ]
        assert size[-1] > size[0]
        # unchanged hits and survey: nothing redrawn; a new run removes every node
        before = [view.targets[0][0], view.stations[0]]
        view.update(last, log)
        assert [view.targets[0][0], view.stations[0]] == before
        # a new forecast list: only the targets whose forecast changed are redrawn
        changed = dataclasses.replace(last.hits[1], probability=last.hits[1].probability / 2)
        nodes = {k: v[0] for k, v in view.targets.items()}
        view.update(dataclasses.replace(last, hits=[last.hits[0], changed, last.hits[2]]), log)
        assert [view.targets[k][0] is nodes[k] for k in (0, 1, 2)] == [True, False, True]
        assert f"{100 * changed.probability:.0f} %" in view.targets[1][1].text
        view.new_run(res.info)
        assert view.targets == {} and view.stations == []
    finally:
        srv.stop()
