"""Headers of the deliverable downloads: a Content-Disposition that any scenario name is safe in.

The filename comes from the scenario's name, which a user types: it may hold quotes, semicolons,
CR/LF or non-ASCII letters. The header carries an ASCII fallback (`filename="..."`, every
character outside [A-Za-z0-9._-] replaced by "_") and the exact name per RFC 6266 / RFC 5987
(`filename*=UTF-8''...`, percent-encoded), so nothing in the name can end the header, add a
parameter or fail to encode.
"""

from __future__ import annotations

import re
import unicodedata
from typing import Literal
from urllib.parse import quote

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
MAX_FILENAME_CHARS = 150


def ascii_filename(name: str) -> str:
    """A plain-ASCII stand-in for `name` (accents dropped, anything else → "_")."""
    plain = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    out = _UNSAFE.sub("_", plain).strip("._") or "download"
    return out[:MAX_FILENAME_CHARS]


def content_disposition(kind: Literal["attachment", "inline"], filename: str) -> str:
    """`attachment; filename="ascii"; filename*=UTF-8''exact` (header-safe for any name)."""
    exact = "".join(ch for ch in filename if unicodedata.category(ch)[0] != "C")  # no CR/LF/NUL
    exact = exact[:MAX_FILENAME_CHARS] or "download"
    return (
        f"{kind}; filename=\"{ascii_filename(filename)}\"; filename*=UTF-8''{quote(exact, safe='')}"
    )
