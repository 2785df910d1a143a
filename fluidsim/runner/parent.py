"""A process that ends when its parent does: a trial process (runner.worker) and a cold trial's
compiling helpers (runner.ahead) both call die_with_parent at their start."""
from __future__ import annotations

import os
import sys
import threading
import time

PARENT_ENV = "FLUIDSIM_PARENT_PID"
"""The parent's pid, set by whoever starts a trial process: the process ends when that parent does."""


def die_with_parent() -> None:
    """End this process when its parent ends: Linux's PR_SET_PDEATHSIG (SIGKILL at once), and
    everywhere a thread that polls the parent's pid twice a second."""
    try:
        parent = int(os.environ.get(PARENT_ENV, ""))
    except ValueError:
        return
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(137)
            time.sleep(0.5)

    if os.getppid() != parent:  # the parent ended before the prctl took hold
        os._exit(137)
    threading.Thread(target=watch, daemon=True, name="fluidsim-parent-watch").start()
