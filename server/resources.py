"""Where the service finds the rig-floor page (web/) and the bundled scenarios (scenarios/).

Looked up in order: an environment variable (DRILLTWIN_WEB_DIR, DRILLTWIN_SCENARIO_DIR), the
source checkout this package runs from (editable install), and the data files a wheel installs
under `<prefix>/share/drilltwin/`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DEFAULT_SCENARIO = "s3-competition-noisy"  # S3 with full noise: the bare `serve` shows a real run
_REPO = Path(__file__).resolve().parent.parent


def _find(env: str, name: str, marker: str) -> Path | None:
    candidates = []
    if os.environ.get(env):
        candidates.append(Path(os.environ[env]))
    candidates += [_REPO / name, Path(sys.prefix) / "share" / "drilltwin" / name]
    for c in candidates:
        if (c / marker).exists() if marker else c.is_dir():
            return c
    return None


def web_dir() -> Path | None:
    """The directory holding index.html, app.js and style.css."""
    return _find("DRILLTWIN_WEB_DIR", "web", "index.html")


def scenario_dir() -> Path | None:
    """The directory holding the bundled scenario YAML files."""
    return _find("DRILLTWIN_SCENARIO_DIR", "scenarios", "")


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario name (file stem) → path."""
    d = scenario_dir()
    if d is None:
        return {}
    return {p.stem: p for p in sorted(d.glob("*.yaml"))}


def scenario_path(given: str) -> Path:
    """A scenario argument as a file: an existing path, else a bundled scenario by name
    (`s3-jam` or `s3-jam.yaml`); the path as given when neither exists (its error names it)."""
    p = Path(given)
    if p.exists() or p.parent != Path("."):
        return p
    return bundled_scenarios().get(p.name.removesuffix(".yaml"), p)
