"""A disk that fills, injected: put this folder on PYTHONPATH (a test's subprocesses inherit it)
and every write to a file whose path matches FLUIDSIM_TEST_FULL (an fnmatch pattern) fails with
ENOSPC, after the first FLUIDSIM_TEST_FULL_SKIP such files have been written. The count is kept in
the file FLUIDSIM_TEST_FULL_COUNT (a byte per file opened for writing), so it spans processes: the
sweep and its trial processes. The write fails, not the open, as on a real full disk.

Covered: builtins.open / io.open (pathlib, numba's cache), os.fdopen (atomic writes) and os.write
(appends). Nothing is patched where FLUIDSIM_TEST_FULL is unset."""
import builtins
import errno
import fnmatch
import io
import os

PATTERN = os.environ.get("FLUIDSIM_TEST_FULL")

if PATTERN:
    SKIP = int(os.environ.get("FLUIDSIM_TEST_FULL_SKIP", "0"))
    COUNT = os.environ["FLUIDSIM_TEST_FULL_COUNT"]
    _open, _fdopen, _write = builtins.open, os.fdopen, os.write
    _full_fds: set[int] = set()

    def _full(path) -> bool:
        """Whether a file opened for writing at ``path`` is one the full disk refuses (counted)."""
        path = os.path.abspath(os.fspath(path)) if not isinstance(path, int) else _fd_path(path)
        if not fnmatch.fnmatch(path, PATTERN):
            return False
        fd = os.open(COUNT, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        try:
            _write(fd, b"x")
            return os.fstat(fd).st_size > SKIP
        finally:
            os.close(fd)

    def _fd_path(fd: int) -> str:
        try:
            return os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            return ""

    def _error():
        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    class _FullFile:
        """A file whose every write finds no space."""

        def __init__(self, handle):
            self._handle = handle

        def write(self, data):
            raise _error()

        def writelines(self, lines):
            raise _error()

        def __getattr__(self, name):
            return getattr(self._handle, name)

        def __iter__(self):
            return iter(self._handle)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self._handle.close()
            return False

    def _writing(mode) -> bool:
        return any(flag in str(mode) for flag in "wax+")

    def open_(file, mode="r", *args, **kwargs):
        handle = _open(file, mode, *args, **kwargs)
        return _FullFile(handle) if _writing(mode) and _full(file) else handle

    def fdopen(fd, mode="r", *args, **kwargs):
        handle = _fdopen(fd, mode, *args, **kwargs)
        return _FullFile(handle) if _writing(mode) and _full(fd) else handle

    def write(fd, data):
        if fd in _full_fds or (fd not in _checked and _check(fd)):
            raise _error()
        return _write(fd, data)

    _checked: set[int] = set()

    def _check(fd: int) -> bool:
        """Whether the file behind ``fd`` (looked at once per open) is a full one (counted)."""
        _checked.add(fd)
        path = _fd_path(fd)
        if path.startswith("/") and fnmatch.fnmatch(path, PATTERN) and _full(path):
            _full_fds.add(fd)
            return True
        return False

    _os_open = os.open

    def os_open(path, flags, *args, **kwargs):
        fd = _os_open(path, flags, *args, **kwargs)
        _checked.discard(fd)
        _full_fds.discard(fd)
        return fd

    builtins.open = io.open = open_
    os.fdopen, os.write, os.open = fdopen, write, os_open
