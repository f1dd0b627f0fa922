"""Atomic writes: a reader sees a file or directory complete or not at all.

Every writer of the project goes through :func:`atomic_file` or :func:`atomic_dir`, so a
job killed at any moment leaves the previous result (or nothing), never half a file.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

__all__ = ["atomic_file", "atomic_dir"]


@contextlib.contextmanager
def atomic_dir(final):
    """Yield a temporary sibling directory; rename it to ``final`` when the block succeeds."""
    final = Path(final)
    tmp = final.with_name(final.name + ".part")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)


@contextlib.contextmanager
def atomic_file(final):
    """Yield a temporary sibling path (same suffix); rename it to ``final`` when the block succeeds.

    The temporary name starts with a dot and keeps the suffix, so format-sniffing writers
    (h5py, numpy, PyVista) write the right format to it.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.stem}.part{final.suffix}")
    try:
        yield tmp
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise
    os.replace(tmp, final)
