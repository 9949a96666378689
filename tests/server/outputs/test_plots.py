"""The PNG plots: drawn without pyplot, so no library import chooses a matplotlib backend."""

from __future__ import annotations

import subprocess
import sys

from server.outputs.plots import write_plots
from tests.conftest import run_scenario

PNG = b"\x89PNG\r\n\x1a\n"


def test_write_plots_writes_two_pngs(tmp_path):
    files = write_plots(run_scenario("s1-simple"), tmp_path)
    assert [f.name for f in files] == ["path.png", "drilling.png"]
    for f in files:
        data = f.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000


def test_importing_the_writers_sets_no_backend():
    code = (
        "import sys, matplotlib\n"
        "import server.outputs.run_files, server.outputs.end_of_well, server.outputs.plots\n"
        "print('matplotlib.pyplot' in sys.modules, matplotlib.rcParams._get_backend_or_none())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout.split()
    assert out == ["False", "None"]
