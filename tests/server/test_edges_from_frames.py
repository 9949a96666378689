"""A recorded list of Frames drives every edge as the live twin does: the session's state, the
3-D scene and the deliverables come out equal (no Twin object behind the replay)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from server.outputs.end_of_well import end_of_well_html
from server.scene import Scene
from server.session import Session
from sim_core.config import scenario_from_dict
from sim_core.deliverables import survey_csv_text
from sim_core.playback import FramePlayer
from sim_core.twin import Twin
from tests.golden.record import ROOT

VOLATILE = ("seq", "wall_time_s")


def _short_surveyed_scenario():
    from sim_core.config import load_scenario

    data = load_scenario(ROOT / "scenarios" / "s3-competition-surveys.yaml").model_dump()
    data["max_sim_time_s"] = 2500.0  # into the directional section, surveys taken
    return scenario_from_dict(data)


def _drive(session: Session) -> list:
    """Step the session's run to its end on this thread, as its own thread would."""
    session.state = "running"
    session._debt = math.inf
    frames = session._advance(deadline=math.inf)
    session._publish()
    session._scene_call("update", frames, session.record, session.latest["status"])
    return frames


@pytest.fixture(scope="module")
def pair():
    sc = _short_surveyed_scenario()
    servers = [viser.ViserServer(host="127.0.0.1", port=0, verbose=False) for _ in range(2)]
    live = Session(sc, autostart=False)
    live.attach_scene(Scene(servers[0], live))
    frames = _drive(live)
    info = live.record.info
    replay = Session(sc, autostart=False, runner=FramePlayer(info, frames))
    assert not isinstance(replay.twin, Twin)
    replay.attach_scene(Scene(servers[1], replay))
    _drive(replay)
    yield live, replay
    for s in servers:
        s.stop()


def test_the_session_state_from_frames_equals_the_live_one(pair):
    live, replay = pair
    a = {k: v for k, v in live.latest.items() if k not in VOLATILE}
    b = {k: v for k, v in replay.latest.items() if k not in VOLATILE}
    assert a["frame"] is not None and a["recent_transitions"]
    # the one thing that differs: a replay says it is one, with the span it can seek in
    assert a["status"]["replay"] is None
    span = b["status"]["replay"]
    assert span["start_s"] == 0.0 and span["end_s"] == pytest.approx(a["frame"]["t_s"])
    a["status"] = {k: v for k, v in a["status"].items() if k != "replay"}
    b["status"] = {k: v for k, v in b["status"].items() if k != "replay"}
    assert a == b
    assert live.record.summary() == replay.record.summary()
    assert live.record.summary()["survey"]["stations"] >= 3


def test_the_scene_from_frames_equals_the_live_one(pair):
    live, replay = pair
    sa, sb = live.scene, replay.scene
    for name in ("true_path", "est_path"):
        pa, pb = getattr(sa, name), getattr(sb, name)
        assert pa.n_points == pb.n_points > 10
        np.testing.assert_array_equal(np.array(pa.tail), np.array(pb.tail))
    assert sa.md_status.content == sb.md_status.content
    assert sa.md_transitions.content == sb.md_transitions.content
    for plot in ("p_wob", "p_modes"):
        for x, y in zip(getattr(sa, plot).data, getattr(sb, plot).data, strict=True):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_the_deliverables_from_frames_equal_the_live_ones(pair):
    live, replay = pair
    (_, ra), (_, rb) = live._do_result().data, replay._do_result().data
    assert survey_csv_text(ra) == survey_csv_text(rb)
    assert end_of_well_html(ra) == end_of_well_html(rb)


def test_rig_actions_are_refused_on_a_recording(pair):
    _, replay = pair
    res = replay._do_bent_angle(replay.sc.bha.bent_angles_available_deg[0])
    assert not res.ok and res.code == 409 and "recording" in res.message
