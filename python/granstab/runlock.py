"""One writer per run file: an exclusive OS lock (flock) on a lock file
beside it, `<file>.lock`, holding the writer's process id. The run file
itself cannot carry the lock, since every commit replaces it by a rename.
Readers take no lock (a reader sees the last complete file)."""

from __future__ import annotations

import contextlib
import fcntl
import os

from .errors import InvalidInput


def lock_path(path: str) -> str:
    return os.fspath(path) + ".lock"


class RunFileBusy(InvalidInput):
    """Another process is writing the run file."""


@contextlib.contextmanager
def exclusive_writer(path: str):
    """Hold the run file's lock for the duration of the block; another
    process holding it is a RunFileBusy naming the file and that process.
    The lock file is removed on leaving."""
    lock = lock_path(path)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise RunFileBusy(
                f"{path}: another process ({holder}) is writing this run file (lock {lock}); "
                "wait for it to finish, or use another output file"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        # the file we locked may have been removed by a writer that just
        # finished: then lock the new one
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 64, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    return f"pid {text}" if text.isdigit() else "unknown process"
