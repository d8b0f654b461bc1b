"""Fingerprints of source code, for caches whose contents depend on that code."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

__all__ = ["source_fingerprint"]


def source_fingerprint(files: Iterable[Path], length: int = 12) -> str:
    """sha256 (first `length` hex digits) over the names and bytes of `files`, in sorted order.

    A cache keyed on this is invalidated by any change to the code that produced its contents,
    so nobody has to remember to bump a version string.
    """
    h = hashlib.sha256()
    for path in sorted(Path(f).resolve() for f in files):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:length]
