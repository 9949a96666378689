"""The signal table is held once; the README's mapping table lists every signal and code."""

from __future__ import annotations

from pathlib import Path

from server.riglink.signals import SIGNALS, canonical_unit
from sim_core.units import same_dimension

README = Path(__file__).resolve().parents[3] / "README.md"


def test_every_signal_has_a_convertible_wire_unit():
    for s in SIGNALS.values():
        assert same_dimension(canonical_unit(s.wire_unit), s.si_unit), s.name
        assert s.lo < s.hi


def test_readme_mapping_table_lists_every_signal():
    text = README.read_text()
    section = text[text.index("## Mirror a rig") :]
    section = section[: section.index("\n## ", 5)]
    for s in SIGNALS.values():
        assert s.name in section, s.name
        if s.wits:
            assert s.wits in section, s.wits
