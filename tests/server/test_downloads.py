"""Deliverable downloads: a Content-Disposition that no scenario name can break, and a clear 409
(not a 500) while the run has no frames."""

from __future__ import annotations

import re
from urllib.parse import unquote

import pytest

from server.downloads import ascii_filename, content_disposition
from tests.server.conftest import wait_for

NAMES = [
    "s3-competition-noisy",
    "Bohrung Süd – Ølen 井",
    'a"; filename=evil.exe',
    "line\r\nSet-Cookie: x=1",
    "tab\there; semi;colon",
    "\x00\x7f",
    "../../etc/passwd",
]


PARAM = re.compile(r';\s*([A-Za-z*]+)=("(?:[^"\\]|\\.)*"|[^;]*)')


def params(header: str) -> dict[str, str]:
    """The parameters after the disposition type, as a strict reader splits them."""
    rest = header[header.index(";") :]
    found = PARAM.findall(rest)
    assert "".join(f"; {k}={v}" for k, v in found) == rest, header  # nothing left unparsed
    return {k: v.strip('"') for k, v in found}


@pytest.mark.parametrize("name", NAMES)
def test_header_safe_for_any_name(name):
    h = content_disposition("attachment", f"{name}-run1-survey.csv")
    h.encode("latin-1")  # encodable as an HTTP header: no 500 for non-ASCII names
    assert "\r" not in h and "\n" not in h
    assert h.startswith("attachment; ")
    p = params(h)
    assert set(p) == {"filename", "filename*"}  # no injected parameter
    assert all(ch.isascii() and (ch.isalnum() or ch in "._-") for ch in p["filename"])
    exact = unquote(p["filename*"].removeprefix("UTF-8''"))
    assert exact.endswith("-run1-survey.csv")
    assert "/" not in p["filename"] and not p["filename"].startswith(".")


def test_ascii_fallback_keeps_letters():
    assert ascii_filename("Bohrung Süd.csv") == "Bohrung_Sud.csv"
    assert ascii_filename("井") == "download"


def test_idle_run_has_no_deliverables_yet(fresh):
    _, c = fresh(speed=50.0)
    r = c.post("/api/actions/reset", json={"start": False})
    assert r.status_code == 200 and r.json()["status"]["state"] == "idle"
    for what in ("survey.csv", "report.html"):
        r = c.get(f"/api/deliverables/{what}")
        assert r.status_code == 409, r.text
        assert "no frames yet" in r.json()["detail"]


@pytest.mark.parametrize("name", ["Bohrung Süd – Ølen 井", 'a"; filename=evil.exe', "a\r\nb"])
def test_download_with_hostile_names(fresh, name):
    _, c = fresh(speed=200.0)
    sc = {"name": name, "targets": [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]]}
    r = c.post("/api/actions/scenario", json={"scenario": sc})
    assert r.status_code == 200, r.text
    run = r.json()["status"]["run_id"]

    def stepped() -> bool:
        s = c.get("/api/state").json()
        return s["status"]["run_id"] == run and s["t_s"] > 1.0

    wait_for(stepped, what="a few frames of the new run")
    r = c.get("/api/deliverables/survey.csv")
    assert r.status_code == 200 and r.text
    p = params(r.headers["content-disposition"])
    assert set(p) == {"filename", "filename*"}
    assert unquote(p["filename*"].removeprefix("UTF-8''")).startswith(name.replace("\r\n", ""))


def test_a_download_queued_behind_a_new_run_sees_the_new_run():
    """The check for frames is made on the session thread with the snapshot: a download queued
    in the same drain as the swap of a new run (the loop's next run, say) is a 409 for the new
    run, not a 200 with nothing in it; a snapshot carries its own run id."""
    import concurrent.futures

    from server.session import Session
    from sim_core.twin import Twin
    from tests.server.conftest import s3_noisy

    s = Session(s3_noisy(), speed=50.0)  # not started: the drain is driven by hand
    s._debt = 2.0
    s._advance(deadline=float("inf"))
    got = s._do_result()
    assert got.ok and got.data[0] == 0 and got.data[1].frames

    swap, result = concurrent.futures.Future(), concurrent.futures.Future()
    twin = Twin(s.sc, seed=5)
    s._actions.put(("swap", {"scenario": s.sc, "twin": twin, "what": "loop"}, swap))
    s._actions.put(("result", {}, result))
    s._drain()
    assert swap.result(0).ok and s.run_id == 1
    res = result.result(0)
    assert res.code == 409 and "no frames yet" in res.message


def test_the_file_is_named_for_the_run_downloaded(fresh):
    """The name comes from the snapshot: its scenario and its run id."""
    _, c = fresh(speed=200.0)
    wait_for(lambda: c.get("/api/state").json()["t_s"] > 1.0, what="frames")
    r = c.get("/api/deliverables/survey.csv")
    assert r.status_code == 200
    assert 'filename="s3-competition-noisy-run0-survey.csv"' in r.headers["content-disposition"]
