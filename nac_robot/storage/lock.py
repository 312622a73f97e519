"""A lock on a run folder, so that two jobs never write the same folder at once.

:class:`RunLock` holds an exclusive ``flock`` on ``FOLDER/run.lock`` for as long as the job runs,
and writes into the file who holds it (process id, host, command line, start time). A second job
asking for the same folder gets :class:`RunFolderLockedError`, whose one-line message names the
holder. The kernel drops a ``flock`` when its process dies, however it dies (SIGKILL included), so
a lock file left by a killed job is simply taken over by the next one, which can say whose it was
(:attr:`RunLock.taken_over`). POSIX only (``fcntl``), like the rest of the project's tooling.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from nac_robot.errors import NacRobotError

LOCK_NAME = "run.lock"
"""The lock file in a run folder."""


class RunFolderLockedError(NacRobotError):
    """Another process holds the lock of the run folder."""


def _holder_text(info: dict[str, object]) -> str:
    pid = info.get("pid", "?")
    command = str(info.get("command") or "").strip()
    started = info.get("started")
    where = f" on {info['host']}" if info.get("host") not in (None, socket.gethostname()) else ""
    text = f"process {pid}{where}"
    if command:
        text += f" ({command[:160]}"
        text += f", started {started})" if started else ")"
    return text


class RunLock:
    """An exclusive lock on a run ``folder`` (created); a context manager. ``command`` is recorded
    as the holder's command line (default: this process's)."""

    def __init__(self, folder: str | Path, *, command: str | None = None) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.command = command if command is not None else " ".join(sys.argv)
        self.taken_over: dict[str, object] | None = None
        """The record of a killed process whose lock file was taken over (None: there was none)."""
        self._fd: int | None = None

    def acquire(self) -> RunLock:
        """Take the lock, or raise :class:`RunFolderLockedError` naming its holder."""
        if self._fd is not None:
            return self
        self.folder.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = self._read(fd)
                os.close(fd)
                raise RunFolderLockedError(
                    f"run folder {self.folder} is in use by {_holder_text(holder)}; wait for it to "
                    "finish or stop it, or choose another --out-dir"
                ) from None
            try:  # a holder that was releasing may have removed the file we opened: retry
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        previous = self._read(fd)
        self.taken_over = previous if previous.get("pid") else None
        record = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": self.command,
            "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(record) + "\n").encode(), 0)
        os.fsync(fd)
        self._fd = fd
        return self

    @staticmethod
    def _read(fd: int) -> dict[str, object]:
        try:
            data = os.pread(fd, 4096, 0).decode(errors="replace")
            info = json.loads(data) if data.strip() else {}
        except (OSError, ValueError):
            return {}
        return info if isinstance(info, dict) else {}

    def release(self) -> None:
        """Remove the lock file and drop the lock. Idempotent."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)  # while still held: no one else has it
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
