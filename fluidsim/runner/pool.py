"""K trials at once on this machine (``fluidsim sweep --workers K``), in reused worker processes
where the JIT mode allows it. Numba-free: the workers import numba, this module never does.

A ``jit: warm`` or ``jit: off`` trial has nothing to compile in its first frame either way, so it
runs in a reused worker (``python -m fluidsim.runner.worker --serve``), one of K slots, each
holding a worker keyed by what a process fixes when it starts: its numba threads, its JIT mode
and its cache folder (a warm worker's own empty folder, made when it starts; none for off). A
trial whose key differs from its slot's worker gets a new worker. ``cold`` and ``cached`` trials
keep a fresh process each, by their definition, in the same slots.

All processes are started, fed and read from the calling thread (a selector over their
stdout), so Linux's parent-death signal, which follows the thread that started a child, holds
for as long as the sweep does: workers die with their parent, even one killed by SIGKILL
(``parent.die_with_parent``). A worker that dies in a trial (a segfault, the OOM killer) has
that trial recorded as failed, not retried (a trial that kills its process would kill the next
one too), and is replaced for the next trial. A trial past its ``timeout_s`` is killed with its
worker, recorded as timed out.
"""
from __future__ import annotations

import os
import selectors
import shutil
import subprocess
import sys
import time
import uuid
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from ..diskfull import DiskFull

REUSED = ("warm", "off")
"""JIT modes whose trials run in reused workers."""


@dataclass
class _Process:
    """A trial process and its pipes: reused (serving many trials) or for one trial."""

    proc: subprocess.Popen
    key: tuple
    log: Path
    remove: str | None  # a folder to remove when the process ends (its fresh numba cache)
    reused: bool
    fd: int  # the read end of the process's protocol pipe (worker.PROTOCOL_ENV)
    buffer: bytes = b""

    def end(self, kill: bool = False) -> int:
        """End the process (killed, or at the end of its input: a served worker then exits, a
        one-trial one already has) and return its exit code; its log and folders stay."""
        if self.proc.poll() is None:
            try:
                if kill:
                    self.proc.kill()
                else:
                    self.proc.stdin.close()
            except OSError:
                pass
            try:
                self.proc.wait(timeout=None if kill else 5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def stop(self, kill: bool = False) -> None:
        """End the process and remove what it leaves: its pipes, its fresh cache, its log."""
        self.end(kill)
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
        if self.remove:
            shutil.rmtree(self.remove, ignore_errors=True)
        self.log.unlink(missing_ok=True)


@dataclass
class _Trial:
    config: object
    trial: int
    process: _Process
    tmp: object  # the trial's TemporaryDirectory
    out: Path
    state: Path | None
    log_offset: int
    threads: int
    threads_why: str
    cache_note: str
    deadline: float | None
    started: bool = False  # the worker said ``start``: the trial reached a live process


class WorkerPool:
    """Run trials K at once; ``run`` yields (config, trial, outcome) as each ends."""

    def __init__(self, workers: int, restart: str | None = None, vtk_dir: str | None = None):
        self.workers, self.restart, self.vtk_dir = int(workers), restart, vtk_dir
        self._idle: list[_Process | None] = [None] * self.workers  # each slot's reused worker
        self._running: dict[int, _Trial] = {}
        self._resent: set[tuple[str, int]] = set()
        self.started = {"reused": 0, "fresh": 0}
        """Processes started: reused workers, and fresh processes of cold and cached trials."""

    def pids(self) -> list[int]:
        """The pids of the trial processes alive now (tests kill them)."""
        found = [t.process.proc.pid for t in self._running.values()]
        found += [p.proc.pid for p in self._idle if p is not None and p.proc.pid not in found]
        return found

    # -- starting --------------------------------------------------------------------------
    def _spawn(self, key: tuple, jit: str, threads: int, cache_dir, remove, scratch: Path, reused: bool) -> _Process:
        from ..diskfull import full_as
        from .run import trial_environment
        from .worker import PROTOCOL_ENV

        log = scratch / f"worker-{uuid.uuid4().hex[:12]}.log"
        read, write = os.pipe()
        try:
            env = trial_environment(jit, threads, cache_dir)
            env[PROTOCOL_ENV] = str(write)
            with full_as(log), open(log, "wb") as err:  # stdout and stderr to the log: the protocol has a pipe
                proc = subprocess.Popen([sys.executable, "-m", "fluidsim.runner.worker", "--serve"],
                                        stdin=subprocess.PIPE, stdout=err, stderr=err, bufsize=0, env=env,
                                        pass_fds=(write,))
        except BaseException:
            os.close(read)
            raise
        finally:
            os.close(write)
        self.started["reused" if reused else "fresh"] += 1
        return _Process(proc, key, log, remove, reused, read)

    def _start(self, slot: int, config, trial: int, want_state: bool, scratch: Path) -> None:
        from ..cpus import resolve_threads
        from .run import trial_setup
        from .timing import fresh_cache_dir

        if config.jit in REUSED:
            threads, why = resolve_threads(config.threads, self.workers)
            key = (threads, config.jit)
            process = self._idle[slot]
            if process is not None and (process.key != key or process.proc.poll() is not None):
                process.stop()
                process = None
            if process is None:
                cache = fresh_cache_dir(scratch) if config.jit == "warm" else None
                process = self._spawn(key, config.jit, threads, cache, cache, scratch, reused=True)
                self._idle[slot] = process
            note = "none (JIT off)" if config.jit == "off" else "empty when the worker started (a folder per worker)"
        else:
            threads, why, cache, remove, note = trial_setup(config, self.workers, scratch)
            process = self._spawn((threads, config.jit, cache), config.jit, threads, cache, remove, scratch,
                                  reused=False)
        try:
            self._send(slot, process, config, trial, want_state, scratch, threads, why, note)
        except BaseException:
            if not process.reused:
                process.stop(kill=True)
            raise

    def _send(self, slot, process, config, trial, want_state, scratch, threads, why, note) -> None:
        from .run import trial_dir, write_spec

        tmp = trial_dir(scratch)
        folder = Path(tmp.name)
        spec = {"config": config.model_dump(mode="json"), "trial": trial, "threads": threads, "slots": self.workers,
                "state_path": str(folder / "state.npz") if want_state else None, "restart_path": self.restart,
                "vtk_dir": self.vtk_dir}
        write_spec(folder / "spec.json", spec)
        offset = process.log.stat().st_size if process.log.exists() else 0
        deadline = time.monotonic() + config.timeout_s if config.timeout_s else None
        self._running[slot] = _Trial(config, trial, process, tmp, folder / "result.json",
                                     folder / "state.npz" if want_state else None, offset, threads, why, note, deadline)
        try:
            process.proc.stdin.write(f"{folder / 'spec.json'}\t{folder / 'result.json'}\n".encode())
            process.proc.stdin.flush()
            if not process.reused:
                process.proc.stdin.close()  # one trial, then the process ends
        except OSError:  # it died before the trial began: its end of output says so
            pass

    # -- ending ----------------------------------------------------------------------------
    def _finish(self, slot: int, ended: str = "") -> tuple:
        """The outcome of the trial in ``slot``: ``ended`` is '' (it said done), 'died' or 'expired'."""
        from .run import outcome, read_result

        running = self._running.pop(slot)
        process = running.process
        if ended or not process.reused:  # killed, or a one-trial process ending once it said done
            process.end(kill=bool(ended))
        stderr = ""
        try:
            with open(process.log, "rb") as log:
                log.seek(running.log_offset)
                stderr = log.read().decode(errors="replace")
        except OSError:
            pass
        code = process.proc.returncode
        if ended == "died" and not running.out.exists():
            last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
            kind = "reused worker" if process.reused else "trial process"
            result = {"frames": [], "stages": [], "status": f"error: {kind} ended with code {code} in this trial "
                      "(recorded as failed, not retried; a new worker takes the next trial)"
                      + (f" ({last})" if last else "")}
        else:
            result = read_result(running.out, stderr, code, ended == "expired", running.config)
        state = running.state.read_bytes() if running.state is not None and running.state.exists() else None
        running.tmp.cleanup()
        if ended or not process.reused:
            process.stop()
            if process is self._idle[slot]:
                self._idle[slot] = None
        done = outcome(result, code, stderr, running.threads, running.threads_why, running.cache_note, state)
        done["fresh_process"] = bool(result.get("fresh_process", True))
        return running.config, running.trial, done

    def _read(self, slot: int, on_frame):
        """Read what the process in ``slot`` said: ('done', outcome) where its trial ended,
        ('again', (config, trial)) where its worker died before the trial reached it, else None."""
        from ..diskfull import full_error_of

        running = self._running[slot]
        process = running.process
        try:
            data = os.read(process.fd, 65536)
        except OSError:
            data = b""
        if not data:
            process.proc.wait()
            key = (running.config.name, running.trial)
            if not running.started and process.reused and key not in self._resent:
                self._resent.add(key)  # it died idle, before this trial began: not the trial's doing
                self._running.pop(slot)
                process.stop(kill=True)
                running.tmp.cleanup()
                self._idle[slot] = None
                return "again", (running.config, running.trial)
            return "done", self._finish(slot, "died")
        process.buffer += data
        *lines, process.buffer = process.buffer.split(b"\n")
        for raw in lines:
            line = raw.decode(errors="replace")
            if line == "start":
                running.started = True
            elif line.startswith("frame ") and line[6:].isdigit():
                on_frame(running.config, running.trial, int(line[6:]))
            elif line == "done":
                return "done", self._finish(slot)
            elif line.startswith("full "):
                raise full_error_of(line[5:])
        return None

    def run(self, todo, want_state: bool, on_frame, scratch: Path):
        from ..diskfull import full_as

        scratch = Path(scratch)
        with full_as(scratch):
            scratch.mkdir(parents=True, exist_ok=True)
        pending = deque(todo)
        selector = selectors.DefaultSelector()
        try:
            while pending or self._running:
                for slot in range(self.workers):
                    if slot not in self._running and pending:
                        config, trial = pending.popleft()
                        self._start(slot, config, trial, want_state, scratch)
                        selector.register(self._running[slot].process.fd, selectors.EVENT_READ, slot)
                now = time.monotonic()
                deadlines = [t.deadline for t in self._running.values() if t.deadline is not None]
                wait = min([1.0, *(max(d - now, 0.0) for d in deadlines)])
                ended, full = [], None
                for key, _ in selector.select(timeout=wait):
                    slot = key.data
                    try:
                        said = self._read(slot, on_frame)
                    except DiskFull as exc:  # the trials that ended beside it are recorded first
                        full = full or exc
                        continue
                    if said is not None:
                        selector.unregister(key.fd)
                        if said[0] == "again":
                            pending.appendleft(said[1])
                        else:
                            ended.append(said[1])
                now = time.monotonic()
                for slot, running in list(self._running.items()):
                    if running.deadline is not None and now >= running.deadline:
                        selector.unregister(running.process.fd)
                        ended.append(self._finish(slot, "expired"))
                yield from ended
                if full is not None:
                    raise full
        finally:
            selector.close()
            self.close(kill=True)

    def close(self, kill: bool = False) -> None:
        """End every process: idle workers at the end of their input, the rest killed."""
        for slot in list(self._running):
            running = self._running.pop(slot)
            running.process.stop(kill=True)
            running.tmp.cleanup()
        for slot, process in enumerate(self._idle):
            if process is not None:
                process.stop(kill=kill)
                self._idle[slot] = None
