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


def test_the_report_gives_each_targets_hit_probability_and_whether_it_came_true():
    import re

    r = surveyed_run()
    page = end_of_well_html(r)
    s = r.summary
    assert "<h2>Hit probability</h2>" in page
    table = page[page.index('<table class="hits">') :]
    table = table[: table.index("</table>")]
    rows = re.findall(r"<tr>(.*?)</tr>", table)[1:]  # after the header
    radii = s["self_grade"]["radii_m"]
    assert len(rows) == len(s["targets"]) == len(s["hit_probability"])
    for row, h in zip(rows, s["hit_probability"], strict=True):
        cells = re.findall(r"<td>(.*?)</td>", row)
        miss = s["target_errors_actual"][h["index"]]
        assert cells[0] == str(h["index"] + 1)
        assert cells[1] == "at its depth"  # the run passed every target's depth
        assert cells[2] == f"{100 * h['probability']:.0f}"
        assert cells[3] == f"{100 * h['probability_user']:.0f}"
        assert cells[6] == ("yes" if miss <= radii[0] else "no")
        assert cells[7] == ("yes" if miss <= radii[1] else "no")
        assert cells[8] == f"{1000 * miss:.1f}"
    assert f"NEES {s['self_grade']['bit_position_nees']:.2f}" in page
    # the guidance recorded at each target's depth carries its ± for the targets after it
    assert re.search(r"<td>\d+\.\d ± \d+\.\d</td>", page)
