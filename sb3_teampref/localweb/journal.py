"""An append-only journal of JSON records, each fsynced before :meth:`Journal.append` returns.

The labelling page and the study pages write every answer, action and page transition here
*before* the server replies, so a closed tab, a reload or a crash loses nothing the person
saw acknowledged. One JSON object a line, each with a UTC ``time`` (ISO 8601, milliseconds).
A last line cut short by a crash is left out when the journal is read back.
"""

from __future__ import annotations

import json
import os
import threading
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

__all__ = ["Journal", "read_journal", "utc_now"]


def utc_now() -> str:
    """The time now in UTC, ISO 8601 with milliseconds (the journal's ``time``)."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class Journal:
    """An append-only JSON-lines file, made (and its name fsynced) on the first record.

    :param path: the journal file; its folder is made when needed.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._file: IO[bytes] | None = None
        self._lock = threading.Lock()

    def append(self, record: dict[str, Any]) -> dict[str, Any]:
        """Write one record with its ``time`` (unless it has one), fsync it, return it as written.

        :param record: JSON types only (no NaN).
        """
        written = {**record, "time": record.get("time") or utc_now()}
        line = (json.dumps(written, allow_nan=False) + "\n").encode()
        with self._lock:
            if self._file is None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                new = not self.path.exists()
                self._file = open(self.path, "ab")  # kept open; close() closes it
                if new:  # the new file's name is durable too
                    folder = os.open(self.path.parent, os.O_RDONLY)
                    try:
                        os.fsync(folder)
                    finally:
                        os.close(folder)
            self._file.write(line)
            self._file.flush()
            os.fsync(self._file.fileno())
        return written

    def close(self) -> None:
        """Close the file; a later :meth:`append` opens it again."""
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None


def read_journal(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a journal, oldest first; a torn last line (a crash mid-write) is left out.

    :param path: the journal file.
    :raises ValueError: for a line before the last that is not JSON, naming it.
    """
    path = Path(path)
    records = []
    lines = path.read_bytes().split(b"\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if number == len(lines):  # the torn tail of an interrupted write
                break
            raise ValueError(f"{path}: line {number} is not JSON") from None
    return records
