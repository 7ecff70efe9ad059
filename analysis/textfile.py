"""Open a table for reading or writing, gzip-compressed when its name ends in ``.gz``.

Model runs are kept in the repository (``docs/model/runs``) so that a report can be assembled over
several sessions; compressed they take a fraction of the room. A compressed file is written with a
zero timestamp in its header, so the same rows always give the same bytes and a re-run that changes
nothing changes nothing in git.
"""

from __future__ import annotations

import gzip
import io
from pathlib import Path
from typing import Literal


def open_text(path: str | Path, mode: Literal["r", "w"], *, encoding: str = "utf-8") -> io.TextIOWrapper:
    """A text handle on ``path`` with newline="" (as the csv module wants); gzip when the name ends in ``.gz``.

    Raises OSError as ``open`` does; a ``.gz`` file that is not gzip raises ``gzip.BadGzipFile`` (an
    OSError) on the first read.
    """
    p = Path(path)
    if not p.name.endswith(".gz"):
        return open(p, mode, newline="", encoding=encoding)  # noqa: SIM115 -- the caller closes it
    packed = gzip.GzipFile(filename=p, mode=mode + "b", mtime=0)  # opens p and closes it with itself
    return io.TextIOWrapper(packed, encoding=encoding, newline="")


def not_gzip(path: str | Path, exc: Exception) -> str:
    """The message for a ``.gz`` table that gzip cannot read (not gzip at all, or cut short)."""
    return f"{path}: not a readable gzip file ({exc}); a .gz table must be gzip-compressed CSV"
