"""The end-of-well report (SPEC §13): one self-contained HTML page with every section."""

from __future__ import annotations

from server.outputs.end_of_well import end_of_well_html, write_report
from tests.conftest import surveyed_run


def test_end_of_well_report_has_every_section(tmp_path):
    r = surveyed_run()
    page = end_of_well_html(r)
    assert page.startswith("<!doctype html>") and page.rstrip().endswith("</html>")
    for text in (
        "End-of-well report",
        "Scores",
        "Guidance when the bit reached each target",
        "Plots",
        "Time in each state",
        "Definitive survey",
        "Events",
        "SURVEY",
        "projected",
    ):
        assert text in page, text
    assert page.count("data:image/png;base64,") == 3  # path, drilling, survey
    s = r.summary
    assert f"{100 * s['score_actual']:.2f}" in page
    for t in s["transitions"]:
        assert t["to"] in page
    p = write_report(r, tmp_path / "r.html")
    assert p.read_text(encoding="utf-8") == page
