"""Finished runs by the hash of their configuration (`sim_core.planning.options.run_key`): one
JSON file per run under the cache directory, written atomically, so a re-run of a plan (or
another plan that shares runs) skips what is done and an interrupted write leaves no half file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


class RunCache:
    """dir/ab/abcdef….json for the key abcdef…; a file that does not parse counts as missing."""

    def __init__(self, directory: str | Path) -> None:
        self.dir = Path(directory)

    def _path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict | None:
        try:
            rec = json.loads(self._path(key).read_text())
        except (OSError, ValueError):
            return None
        return rec if isinstance(rec, dict) and rec.get("key") == key else None

    def put(self, key: str, record: dict) -> None:
        p = self._path(key)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(record))
        os.replace(tmp, p)

    def __len__(self) -> int:
        return sum(1 for _ in self.dir.glob("*/*.json")) if self.dir.exists() else 0
