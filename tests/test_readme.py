"""The README's Quick start works on a fresh machine whose system Python refuses `pip install`
(Debian 12, Ubuntu 24.04: externally-managed-environment): each command makes its own venv."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "drilltwin"


def quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    return [next(ln for ln in b.splitlines() if ln and not ln.startswith("#")) for b in blocks]


def test_quick_start_is_two_commands_in_a_venv():
    cmds = quick_start_commands()
    assert len(cmds) == 2
    for c in cmds:
        assert c.startswith("python3 -m venv .venv && ")
        steps = c.split(" && ")[1:]
        assert all(s.startswith(".venv/bin/") for s in steps), c  # never the system pip
    assert cmds[0].endswith("drilltwin serve")
    assert cmds[1].endswith("pytest -q")


def test_readme_says_browser_tests_need_debian_chromium():
    text = (ROOT / "README.md").read_text()
    assert "Debian's Chromium" in text and "apt-get install chromium" in text


def _wheelhouse_for_these_dependencies() -> Path | None:
    """The Docker test's wheelhouse when it holds exactly this pyproject's dependencies (an
    older one lacks a dependency added since: then pip goes to the index)."""
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    wanted = "\n".join(["setuptools>=68", "wheel", *deps])
    for done in CACHE.glob("wheelhouse-*/complete"):
        if done.read_text() == wanted:
            return done.parent
    return None


@pytest.mark.slow
def test_first_command_installs_and_runs(tmp_path):
    """Command 1 for real in a copy of the checkout (serve → --version so that it ends);
    installs from the wheelhouse the Docker test keeps, when there is one (no network)."""
    if shutil.which("python3") is None:
        pytest.skip("no python3")
    probe = subprocess.run(["python3", "-m", "venv", str(tmp_path / "probe")], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("python3 -m venv is not available here (Debian: python3-venv)")
    work = tmp_path / "checkout"
    work.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, work / name)
    for name in ("sim_core", "server", "web", "scenarios"):
        shutil.copytree(ROOT / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    wheels = _wheelhouse_for_these_dependencies()
    if wheels is not None:
        env |= {"PIP_NO_INDEX": "1", "PIP_FIND_LINKS": str(wheels)}
    cmd = quick_start_commands()[0].replace("drilltwin serve", "drilltwin --version")
    got = subprocess.run(
        ["bash", "-c", cmd], cwd=work, env=env, capture_output=True, text=True, timeout=1200
    )
    assert got.returncode == 0, got.stderr[-3000:]
    assert got.stdout.strip().splitlines()[-1].startswith("drilltwin ")
