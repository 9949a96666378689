"""`server/planner/scene.py`: a plan's candidate paths in the Viser scene — drawn when asked and
the plan has runs, as many as asked, labelled; not redrawn while nothing changes; cleared when
hidden, when a new plan starts and when the twin drills other targets. And plan.json's
`candidates` (the best options' median runs) from a real plan; and the whole chain in the live
service (REST → the session thread → Viser nodes)."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import numpy as np
import pytest

from server.app import Settings
from server.planner.output import CANDIDATE_PATHS
from server.planner.scene import ROOT_NODE, CandidatePaths, dashed, label_point
from server.planner.state import median_run
from server.testing import LiveServer
from tests.server.conftest import s3_noisy, wait_for
from tests.server.planner.conftest import S3, SMALL_REQUEST


@pytest.fixture
def viser_server():
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def nodes(srv) -> set[str]:
    return {n for n in srv.scene._handle_from_node_name if n.startswith(ROOT_NODE + "/")}


def candidate(rank: int, key: str, seed: int, dz: float = 0.0) -> dict:
    z = np.linspace(0.0, 0.8, 30)
    ref = np.stack([0.25 * z**2, 0.06 * z**2, z], axis=1)
    run = ref + [0.002 * rank, 0.0, dz]
    a, path, ctrl = key.split("-")
    return {
        "rank": rank,
        "option": {
            "key": key,
            "bent_angle_deg": float(a.removesuffix("deg")),
            "path": path,
            "controller": ctrl,
        },
        "stage": "confirmed",
        "median_m": 0.01 * rank,
        "seed": seed,
        "score_m": 0.01 * rank,
        "ref_path_i": ref.round(4).tolist(),
        "true_path_i": run.round(4).tolist(),
    }


def write_plan(path: Path, cands: list[dict], targets=S3) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"targets": targets, "candidates": cands}))
    return path


def test_drawn_when_asked_as_many_as_asked_and_cleared(viser_server, tmp_path):
    plans = {
        "p1": write_plan(
            tmp_path / "p1" / "plan.json",
            [
                candidate(1, "6deg-nmpc-pid", 3),
                candidate(2, "6deg-spline-pid", 1),
                candidate(3, "8deg-spline-mpc", 2),
            ],
        )
    }
    latest = ["p1"]

    def source(pid):
        pid = pid or latest[-1]
        return (pid, plans[pid]) if pid in plans else None

    layer = CandidatePaths(viser_server, source)
    layer.new_run(np.array(S3))
    assert not layer.refresh() and nodes(viser_server) == set()  # nothing asked
    assert layer.legend_html().count("hidden") == 1

    layer.want(show=True, top=2)
    assert layer.refresh()
    got = nodes(viser_server)
    for i in (1, 2):
        assert {f"{ROOT_NODE}/{i}/reference", f"{ROOT_NODE}/{i}/run"} <= got
        assert f"{ROOT_NODE}/{i}/label" in got
    assert not any(n.startswith(f"{ROOT_NODE}/3") for n in got)
    assert [d["option"] for d in layer.drawn] == ["6deg-nmpc-pid", "6deg-spline-pid"]
    assert layer.status()["shown_plan_id"] == "p1"
    label = viser_server.scene._handle_from_node_name[f"{ROOT_NODE}/1/label"]
    assert label.text.startswith("#1 6deg-nmpc-pid")
    assert "6deg-spline-pid" in layer.legend_html()
    assert not layer.refresh()  # nothing changed: nothing redrawn

    layer.want(top=3)
    assert layer.refresh() and f"{ROOT_NODE}/3/run" in nodes(viser_server)

    # the plan progresses: the confirmed median run of option 1 is another seed → redrawn
    write_plan(plans["p1"], [candidate(1, "6deg-nmpc-pid", 5), candidate(2, "6deg-spline-pid", 1)])
    assert layer.refresh()
    assert [d["seed"] for d in layer.drawn] == [5, 1]
    assert not any(n.startswith(f"{ROOT_NODE}/3") for n in nodes(viser_server))

    # the twin drills other targets: cleared, and it says why
    layer.new_run(np.array(S3) + [0.01, 0.0, 0.0])
    assert layer.refresh() and nodes(viser_server) == set()
    assert "other targets" in layer.status()["note"]
    layer.new_run(np.array(S3))
    assert layer.refresh() and len(layer.drawn) == 2

    # a new plan starts (no plan.json yet): cleared until it has runs
    plans["p2"] = tmp_path / "p2" / "plan.json"
    latest.append("p2")
    layer.want(latest=True)
    assert layer.refresh() and nodes(viser_server) == set() and layer.drawn == []
    write_plan(plans["p2"], [])
    assert not layer.refresh()
    assert "no finished run" in layer.status()["note"]
    write_plan(plans["p2"], [candidate(1, "8deg-spline-mpc", 4)])
    assert layer.refresh() and layer.status()["shown_plan_id"] == "p2"
    assert [d["option"] for d in layer.drawn] == ["8deg-spline-mpc"]

    # an older plan by id, then hidden
    layer.want(plan_id="p1")
    assert layer.refresh() and layer.status()["shown_plan_id"] == "p1"
    layer.want(show=False)
    assert layer.refresh() and nodes(viser_server) == set()


def test_candidate_colours_are_none_of_the_scenes_other_colours():
    import server.scene as scene
    import server.scene_ellipses as ellipses
    from server.planner.scene import PALETTE

    others = [getattr(m, n) for m in (scene, ellipses) for n in dir(m) if n.startswith("C_")]
    assert len(PALETTE) == CANDIDATE_PATHS and len(set(PALETTE)) == len(PALETTE)
    for c in PALETTE:
        assert min(np.linalg.norm(np.subtract(c, o)) for o in others) > 60, c


def test_dashes_and_labels_stay_on_the_path():
    pts = np.arange(30.0).reshape(10, 3)
    d = dashed(pts)
    assert d.shape == (5, 2, 3) and np.array_equal(d[1, 0], pts[2])
    spots = [tuple(label_point(pts, r)) for r in range(1, CANDIDATE_PATHS + 1)]
    assert len(set(spots)) == CANDIDATE_PATHS
    assert all(any(np.array_equal(s, p) for p in pts) for s in spots)


def test_plan_json_carries_the_best_options_median_runs(hard_plan):
    doc, planner, out = hard_plan
    on_disk = json.loads((out / "plan.json").read_text())
    cands = on_disk["candidates"]
    ranked = [r for r in doc["ranking"] if r.get("runs")]
    assert [c["option"]["key"] for c in cands] == [r["option"]["key"] for r in ranked][
        :CANDIDATE_PATHS
    ]
    st = planner.state
    for c, row in zip(cands, ranked, strict=False):
        seeds = st.settings.seeds if row["stage"] == "confirmed" else st.settings.screen_seeds
        opt = next(o for o in st.settings.options if o.key == row["option"]["key"])
        med = median_run(st.runs_of(opt, seeds))
        assert c["seed"] == med["seed"] and c["score_m"] == med["score_m"]
        ref, run = np.asarray(c["ref_path_i"]), np.asarray(c["true_path_i"])
        assert ref.shape[1] == 3 and len(ref) > 20 and len(run) > 20
        # both paths reach the depth of the last target (z down, m)
        assert ref[:, 2].max() >= 0.79 and run[:, 2].max() >= 0.75


@pytest.mark.slow
def test_live_service_shows_a_plans_paths_in_the_3d_view():
    small = SMALL_REQUEST
    with (
        LiveServer(
            Settings(scenario=s3_noisy(), port=0, viser_port=0, speed=5.0, plan_workers=1)
        ) as live,
        httpx.Client(base_url=live.url, timeout=30.0) as c,
    ):
        srv = live.app.state.viser
        r = c.post("/api/scene/candidates", json={"show": True, "top": 9})
        assert r.status_code == 422 and "top" in r.text
        r = c.post("/api/scene/candidates", json={"show": True, "plan_id": "nope"})
        assert r.status_code == 404 and "plan_id" in r.json()["detail"]
        assert c.post("/api/scene/candidates", json={"show": True}).status_code == 200
        wait_for(
            lambda: c.get("/api/scene/candidates").json()["note"] == "no plan yet",
            timeout=10,
            what="the layer polled with no plan",
        )
        jid = c.post("/api/plans", json=small).json()["id"]
        st = wait_for(
            lambda: (s := c.get("/api/scene/candidates").json())["drawn"] and s,
            timeout=300,
            what="the plan's candidate drawn",
        )
        assert st["shown_plan_id"] == jid
        assert st["drawn"][0]["option"] == "6deg-spline-pid"
        assert {f"{ROOT_NODE}/1/reference", f"{ROOT_NODE}/1/run"} <= nodes(srv)
        assert live.session.scene_errors == 0
        # hidden from REST: the nodes go, and the panel's checkbox follows
        assert c.post("/api/scene/candidates", json={"show": False}).status_code == 200
        wait_for(lambda: not nodes(srv), timeout=10, what="the candidate nodes removed")
        scene = live.session.scene
        wait_for(lambda: scene.c_cand.value is False, timeout=5, what="the checkbox unticked")
        c.delete(f"/api/plans/{jid}")
