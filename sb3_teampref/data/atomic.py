"""Crash-safe files: write to a temporary file beside the target, fsync, then ``os.replace``.

A process killed mid-write leaves the previous file intact, never a truncated one; this is
what keeps preference labels (a person's time) and checkpoints safe.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

__all__ = ["atomic_save", "atomic_write", "atomic_write_text"]


def atomic_save(path: str | Path, save: Callable[[Path], None]) -> None:
    """Write ``path`` atomically with a function that writes a file by name.

    For savers that take a path and close the file themselves (SB3's ``model.save``,
    ``save_replay_buffer``, ``VecNormalize.save``): ``save`` writes a temporary file beside the
    target, which is then fsynced and renamed over it.

    :param path: the target file; its folder must exist.
    :param save: called with the temporary file's path (suffix ``.tmp``).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        save(Path(tmp))
        with open(tmp, "rb") as file:
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write ``path`` atomically.

    :param path: the target file; its folder must exist.
    :param write: called with a binary file object open for writing.
    """

    def save(tmp: Path) -> None:
        with open(tmp, "wb") as file:
            write(file)

    atomic_save(path, save)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write a text file atomically (UTF-8)."""
    atomic_write(path, lambda file: file.write(text.encode()))
