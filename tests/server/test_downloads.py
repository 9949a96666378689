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
