"""A full disk, told apart from every other failure: a write that fails with ENOSPC or EDQUOT
stops a sweep (exit 1, one line naming the path) instead of being recorded as a failed trial,
since the next trial would fail the same way. A leaf: it imports nothing of fluidsim."""
from __future__ import annotations

import errno
import re
from contextlib import contextmanager

FULL_ERRNOS = frozenset({errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)})
"""No space left on the device; the disk quota exceeded."""

_FULL_TEXT = re.compile(r"\[Errno (%s)\]|No space left on device|Disk quota exceeded"
                        % "|".join(str(code) for code in sorted(FULL_ERRNOS)))


class DiskFull(OSError):
    """A write that found no space: ``path`` is what was being written. ``str()`` is the one line
    a sweep stops with."""

    def __init__(self, path, code: int = errno.ENOSPC):
        super().__init__(code, errno.errorcode.get(code, "ENOSPC"), str(path))
        self.path = str(path)

    def __reduce__(self):  # across processes (a dask worker's result) as it was made
        return (type(self), (self.path, self.errno))

    def __str__(self) -> str:
        why = "disk quota exceeded" if self.errno != errno.ENOSPC else "no space left on the device"
        return f"{self.path}: {why} ({errno.errorcode.get(self.errno, 'ENOSPC')})"


@contextmanager
def full_as(path):
    """Inside the block, an OSError of a full disk becomes DiskFull(``path``)."""
    try:
        yield
    except DiskFull:
        raise
    except OSError as exc:
        if is_full(exc):
            raise DiskFull(path, exc.errno) from exc
        raise


def full_error(exc: BaseException) -> OSError | None:
    """The OSError of a full disk behind ``exc`` (itself, a cause or a context, as numba wraps
    an error of its cache inside a compile error), or None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in FULL_ERRNOS:
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


def is_full(exc: BaseException) -> bool:
    """Whether ``exc`` is a full disk, by its errno or (an error re-raised as text) its message."""
    return full_error(exc) is not None or bool(_FULL_TEXT.search(str(exc)))


def full_path(exc: BaseException, default: str = "") -> str:
    """The path a full-disk error names (its filename), else ``default``."""
    found = full_error(exc)
    name = getattr(found, "filename", None) if found is not None else None
    return str(name) if name else default


def full_line(exc: OSError | None, path: str) -> str:
    """What a trial process says of a full disk: ``full ERRNO PATH`` (``full_error_of`` reads it)."""
    code = exc.errno if exc is not None and exc.errno in FULL_ERRNOS else errno.ENOSPC
    return f"full {code} {path}"


def full_error_of(said: str) -> DiskFull:
    """The DiskFull of a trial process's ``ERRNO PATH`` (after ``full ``)."""
    code, _, path = said.partition(" ")
    return DiskFull(path, int(code)) if code.isdigit() and path else DiskFull(said)
