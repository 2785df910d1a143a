"""Compiling ahead: a cold trial's kernels compiled in parallel processes into its own empty cache.

numba compiles one kernel at a time in a process (its global compiler lock holds through each
compile), so a cold trial pays its kernels' compile times one after another: about 85 compiles,
26 s, for the quadtree at its defaults on an AMD EPYC. With ``compile: parallel`` (the default) a
cold trial whose kernel set has a *kernel list* here starts K - 1 helper processes (K: the cores
this trial may use, ``compile_workers``) before its set-up; each of the K processes takes the
next kernel nobody has claimed, costliest first, and compiles it for the argument types the list
names. numba's ``cache=True`` writes each into the trial's ``NUMBA_CACHE_DIR`` (empty when the
trial began), from which the trial's set-up and frames then load what another process compiled.
The wall time of it all is the trial's ``ahead_jit_ns``, part of its cold start.

The kernel list of a kernel set (``run._kernel_key``: the config less its size, length, seed and
name; and the threads) is what an earlier cold trial of it compiled: each outermost compile of a
kernel numba caches (its callees compile inside it), by module and name, with the numba types of
its arguments (pickled) and its seconds. A list therefore names only what a run passes: the
quadtree's adaptation kernels only where it adapted, its lookup's kernels only for the lookup in
use. Lists live in ``kernel_lists_dir()`` (outside any numba cache, which a cold trial must find
empty), in a folder per ``source_tag()`` (the package's source and the kernel cache tag), so no
list outlives the code that recorded it. A kernel set with no list compiles serially, as each
kernel is first called, and records one; a trial that still compiled a kernel its list lacked
(a code path an earlier trial never reached) adds it.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import time
from functools import lru_cache
from pathlib import Path

LIST_VERSION = 1


def kernel_lists_dir() -> Path:
    """$FLUIDSIM_KERNEL_LISTS, else kernel-lists/ beside the numba cache root."""
    from ..kernels.flags import cache_root

    return Path(os.environ.get("FLUIDSIM_KERNEL_LISTS") or cache_root().parent / "kernel-lists")


@lru_cache(maxsize=1)
def source_tag() -> str:
    """A hash of every Python source of the fluidsim package and of the kernel cache tag (which
    covers plugins' kernel modules): a solver that calls its kernels differently gets new lists."""
    from .timing import cache_tag

    digest = hashlib.sha1(cache_tag().encode())
    root = Path(__file__).resolve().parents[1]
    for source in sorted(root.rglob("*.py")):
        digest.update(str(source.relative_to(root)).encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def list_path(config, threads: int) -> Path:
    """The kernel list of ``config``'s kernel set at ``threads`` threads."""
    from .run import _kernel_key

    key = hashlib.sha1(f"{_kernel_key(config)}|threads={threads}".encode()).hexdigest()[:16]
    return kernel_lists_dir() / source_tag() / f"{config.algorithm}-{key}.pkl"


def read_list(path: Path) -> list[dict]:
    """The kernels of a list in schedule() order ([] where there is none or it cannot be read; an
    entry whose argument types no longer unpickle is left out, alone)."""
    try:
        data = pickle.loads(path.read_bytes())
        if not isinstance(data, dict) or data.get("version") != LIST_VERSION:
            return []
        kernels = []
        for entry in data["kernels"]:
            try:
                kernels.append({**entry, "args": pickle.loads(entry["args"])})
            except Exception:  # noqa: BLE001 - a type numba no longer has: that kernel compiles where called
                continue
        return schedule(kernels)
    except Exception:  # noqa: BLE001 - a damaged list is no list: the trial compiles serially, and records one
        return []


def write_list(path: Path, kernels: list[dict]) -> None:
    """A kernel list, written atomically (a failure to write loses only the list); each entry's
    argument types pickled on their own, so that one that stops unpickling costs only itself."""
    from ..results import atomic_write_bytes

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        entries = [{**kernel, "args": pickle.dumps(kernel["args"])} for kernel in kernels]
        atomic_write_bytes(path, pickle.dumps({"version": LIST_VERSION, "kernels": entries}))
    except (OSError, pickle.PicklingError):
        pass


def kernel_id(module: str, qualname: str, args) -> str:
    """A listed kernel's name: module, qualname and a hash of its argument types' names (numba
    names a type by all that tells it apart; two pickles of one type may differ)."""
    return f"{module}.{qualname}|{hashlib.sha1(str(tuple(args)).encode()).hexdigest()[:12]}"


def resolve(module: str, qualname: str):
    """The dispatcher named ``module``.``qualname`` (a threaded kernel's serial twin,
    ``<name>_serial``, as ``<name>.serial``; a variant ``<name>_<suffix>`` of a _jit.Variants
    kernel as ``<name>.named(suffix)``), or None."""
    import importlib

    try:
        found = importlib.import_module(module)
    except ImportError:
        return None
    for part in qualname.split("."):
        nxt = getattr(found, part, None)
        if nxt is None and "_" in part:
            base, _, suffix = part.rpartition("_")
            twins = getattr(found, base, None)
            nxt = getattr(twins, "serial", None) if suffix == "serial" else \
                twins.named(suffix) if hasattr(twins, "named") else None
        if nxt is None:
            return None
        found = nxt
    return found if hasattr(found, "compile") and hasattr(found, "py_func") else None


def recorder():
    """A numba event listener that lists each compile of a cached, findable kernel (``.kernels``:
    id, module, qualname, args, seconds exclusive of the listed kernels compiled inside it, and
    ``needs``: the ids of those, its callees)."""
    from numba.core.caching import NullCache
    from numba.core.event import Listener

    class Recorder(Listener):
        def __init__(self):
            self.stack: list[list] = []  # [start, seconds of listed kernels inside, their ids]
            self.kernels: list[dict] = []

        def on_start(self, event):
            self.stack.append([time.perf_counter(), 0.0, []])

        def on_end(self, event):
            started, inner, needs = self.stack.pop()
            spent = time.perf_counter() - started
            entry = self._entry(event.data["dispatcher"], event.data["args"])
            if entry is not None:
                entry.update(seconds=spent - inner, needs=needs)
                self.kernels.append(entry)
            if self.stack:  # an unlisted compile (numba's own) passes its listed callees up
                self.stack[-1][1] += spent if entry is not None else inner
                self.stack[-1][2].extend([entry["id"]] if entry is not None else needs)

        @staticmethod
        def _entry(dispatcher, args) -> dict | None:
            func = dispatcher.py_func
            if isinstance(getattr(dispatcher, "_cache", None), NullCache) or \
                    resolve(func.__module__, func.__qualname__) is not dispatcher:
                return None
            try:
                pickle.loads(pickle.dumps(args))
            except Exception:  # noqa: BLE001 - a type that does not pickle back is compiled where called
                return None
            ident = kernel_id(func.__module__, func.__qualname__, args)
            return {"id": ident, "module": func.__module__, "qualname": func.__qualname__, "args": args,
                    "dispatcher": dispatcher}

    return Recorder()


def callees_of(dispatcher, args) -> set[str]:
    """The ids of the kernels a compiled overload calls (its typed IR's calls of dispatchers):
    a callee first compiled under another caller is still one this caller waits for."""
    from numba.core import types

    cres = dispatcher.overloads.get(tuple(args))
    annotation = getattr(cres, "type_annotation", None)
    if annotation is None:
        return set()
    found = set()
    for expr, signature in annotation.calltypes.items():
        if getattr(expr, "op", None) != "call" or signature is None:
            continue
        callee = annotation.typemap.get(expr.func.name)
        if isinstance(callee, types.Dispatcher):
            func = callee.dispatcher.py_func
            found.add(kernel_id(func.__module__, func.__qualname__, signature.args))
    return found


def schedule(kernels: list[dict]) -> list[dict]:
    """``kernels`` in the order processes take them: by the compile time on the longest chain of
    callers each one holds up (its own seconds plus its costliest caller's chain), longest first."""
    callers: dict[str, list[str]] = {}
    for kernel in kernels:
        for need in kernel["needs"]:
            callers.setdefault(need, []).append(kernel["id"])
    seconds = {kernel["id"]: kernel["seconds"] for kernel in kernels}
    chain: dict[str, float] = {}

    def chain_of(ident: str, seen: frozenset = frozenset()) -> float:
        if ident not in chain:
            above = [chain_of(c, seen | {ident}) for c in callers.get(ident, ()) if c in seconds and c not in seen]
            chain[ident] = seconds[ident] + max(above, default=0.0)
        return chain[ident]

    return sorted(kernels, key=lambda kernel: -chain_of(kernel["id"]))


class Listing:
    """A cold trial's kernel list: read at its start, extended with what it still compiled."""

    def __init__(self, config, threads: int):
        from numba.core import event

        self.path = list_path(config, threads)
        self.known = read_list(self.path)
        self._recorder = recorder()
        event.register("numba:compile", self._recorder)

    def close(self) -> None:
        """Stop listening, and add to the list the kernels it lacked that this trial compiled."""
        from numba.core import event

        event.unregister("numba:compile", self._recorder)
        # a compile that raised added no overload: it lists nothing (numba 0.68's Event.is_failed
        # reads true for every end event, so the overloads tell)
        recorded = [kernel for kernel in self._recorder.kernels
                    if tuple(kernel["args"]) in kernel["dispatcher"].overloads]
        ids = {kernel["id"] for kernel in recorded} | {kernel["id"] for kernel in self.known}
        for kernel in recorded:
            try:
                calls = callees_of(kernel["dispatcher"], kernel["args"])
            except Exception:  # noqa: BLE001 - numba's typed IR is not an API: the nesting alone then
                calls = set()
            kernel["needs"] = sorted((set(kernel["needs"]) | calls) & ids - {kernel["id"]})
        seen = {kernel["id"] for kernel in self.known}
        new = [{k: v for k, v in kernel.items() if k != "dispatcher"} for kernel in recorded if kernel["id"] not in seen]
        if new:
            now = read_list(self.path)  # another trial of the kernel set may have written it since
            have = {kernel["id"] for kernel in now}
            write_list(self.path, now + [kernel for kernel in self.known + new if kernel["id"] not in have])


def _claim(claims: Path, name: str, process: int = 0) -> bool:
    try:
        handle = os.open(claims / name, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return False
    os.write(handle, str(process).encode())
    os.close(handle)
    return True


def guard_cache_writes() -> bool:
    """Serialise numba's cache index across processes: IndexDataCacheFile.save reads a
    function's index, adds an entry and writes it back without a lock, so two processes saving two
    signatures of one function at once could both take the first free data file, one signature's
    index entry then naming the other's code. Each save and load of an index holds an flock on
    ``<index>.lock`` (in the processes that compile ahead only). False where there is no flock."""
    try:
        import fcntl
    except ImportError:
        return False
    from numba.core import caching

    cache_file = caching.IndexDataCacheFile
    if getattr(cache_file, "_fluidsim_locked", False):
        return True

    def locked(method):
        def under_lock(self, *args):
            with open(self._index_path + ".lock", "a") as handle:
                fcntl.flock(handle, fcntl.LOCK_EX)
                return method(self, *args)
        return under_lock

    cache_file.save, cache_file.load = locked(cache_file.save), locked(cache_file.load)
    cache_file._fluidsim_locked = True
    return True


def compile_claimed(kernels: list[dict], claims: Path, process: int, poll_s: float = 0.005,
                    stall_s: float = 20.0, helpers: list | None = None) -> list[dict]:
    """Compile the kernels of ``kernels`` (schedule() order) that this process claims first (a
    file in ``claims``), each once the listed callees it needs are compiled (``<i>.done``), so
    that it loads them from the cache; where ``stall_s`` passes with nothing new done, or one of
    ``helpers`` (processes) has died, whatever is free (a dead helper leaves its claim undone).
    Rows of kernel, process, ms, and error where one did not compile (the trial then compiles it
    where it calls it)."""
    index = {kernel["id"]: i for i, kernel in enumerate(kernels)}
    needs = [[index[n] for n in kernel["needs"] if n in index] for kernel in kernels]
    rows = []
    seen, changed = set(), time.monotonic()
    while True:
        names = set(os.listdir(claims))
        if names != seen:
            seen, changed = names, time.monotonic()
        free = [i for i in range(len(kernels)) if str(i) not in names]
        if not free:
            return rows
        ready = [i for i in free if all(f"{n}.done" in names for n in needs[i])]
        stalled = time.monotonic() - changed >= stall_s or any(p.poll() is not None for p in helpers or ())
        if not ready and not stalled:
            time.sleep(poll_s)
            continue
        i = (ready or free)[0]
        if not _claim(claims, str(i), process):
            continue
        kernel = kernels[i]
        start = time.perf_counter()
        row = {"kernel": f"{kernel['module'].removeprefix('fluidsim.')}.{kernel['qualname']}", "process": process}
        dispatcher = resolve(kernel["module"], kernel["qualname"])
        try:
            if dispatcher is None:
                raise LookupError("not found")
            dispatcher.compile(tuple(kernel["args"]))
        except Exception as exc:  # noqa: BLE001 - recorded; the trial compiles it on its first call
            row["error"] = f"{type(exc).__name__}: {exc}"[:200]
        row["ms"] = 1e3 * (time.perf_counter() - start)
        rows.append(row)
        _claim(claims, f"{i}.done", process)


LIST_NAME = "list.pkl"
"""The trial's own list, written into the claims folder before ``go``: every process numbers
the kernels alike, whatever another trial wrote to the kernel set's list meanwhile."""


class Helpers:
    """The helper processes of one cold trial, started early: each imports numba and its
    kernels' modules (no compiling) and waits for ``go`` in the claims folder, which
    compile_ahead writes when its timer starts (the trial's list beside it), so their start-up
    overlaps the trial's own imports and nothing they compile falls outside ``ahead_jit_ns``."""

    def __init__(self, path: Path, count: int, cache_dir: str | None = None):
        from .parent import PARENT_ENV

        self.claims = Path(tempfile.mkdtemp(prefix="fluidsim-claims-"))
        env = dict(os.environ, **{PARENT_ENV: str(os.getpid())})
        if cache_dir:
            env["NUMBA_CACHE_DIR"] = cache_dir
        self.procs: list[subprocess.Popen] = []
        self._closed = False
        try:
            for k in range(1, count):
                with open(self.claims / f"helper-{k}.err", "w") as err:
                    self.procs.append(subprocess.Popen(
                        [sys.executable, "-m", "fluidsim.runner.ahead", str(path), str(self.claims), str(k)],
                        stdout=subprocess.PIPE, stderr=err, text=True, env=env))
        except BaseException:
            self.close()
            raise

    def go(self, kernels: list[dict]) -> None:
        write_list(self.claims / LIST_NAME, kernels)
        _claim(self.claims, "go")

    def collect(self) -> tuple[list[dict], list[str]]:
        """Each helper's rows, and the last line each failed helper wrote on stderr."""
        rows, failed = [], []
        for k, proc in enumerate(self.procs, start=1):
            out, _ = proc.communicate()
            try:
                rows += json.loads(out.strip().splitlines()[-1])
            except (ValueError, IndexError):
                lines = (self.claims / f"helper-{k}.err").read_text(errors="replace").strip().splitlines()
                failed.append(lines[-1][:200] if lines else f"exit code {proc.returncode}")
        return rows, failed

    def close(self) -> None:
        """Kill what still runs and remove the claims folder (once; again does nothing)."""
        if self._closed:
            return
        self._closed = True
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        shutil.rmtree(self.claims, ignore_errors=True)


def start_helpers(config, threads: int, workers: int) -> Helpers | None:
    """The helpers of a cold ``compile: parallel`` trial whose kernel set has a list, started
    before the trial's own imports; None where there is nothing to start, or they could not be."""
    if config.jit != "cold" or config.compile != "parallel" or workers <= 1:
        return None
    try:
        path = list_path(config, threads)  # not read here: unpickling numba's types imports numba
        return Helpers(path, workers) if path.exists() else None
    except OSError:  # no temporary folder, no process: compile_ahead starts them, or compiles serially
        return None


def compile_ahead(listing: Listing, workers: int, helpers: Helpers | None = None) -> tuple[str, list[dict]]:
    """Compile ``listing``'s kernels in this process and ``workers - 1`` helpers (``helpers``,
    started earlier, or started now), into the process's NUMBA_CACHE_DIR; returns what was done
    (the trial's ``compile`` note) and a row per kernel (compile_claimed's). Closes ``helpers``."""
    import numba

    kernels = listing.known
    try:
        if not kernels:
            return "serial: no kernel list for this kernel set yet (this trial records one)", []
        if workers <= 1:
            return "serial: one core for this trial (compile_workers)", []
        if not guard_cache_writes():
            return "serial: no file locks here (fcntl) to share numba's cache between processes", []
        if helpers is None:  # one that finds nothing to claim ends at once
            helpers = Helpers(listing.path, min(workers, len(kernels)), numba.config.CACHE_DIR)
        helpers.go(kernels)
        rows = compile_claimed(kernels, helpers.claims, 0, helpers=helpers.procs)
        more, failed = helpers.collect()
        rows += more
    finally:
        if helpers is not None:
            helpers.close()
    errors = sum("error" in row for row in rows)
    note = (f"parallel: {len(helpers.procs) + 1} processes, {len(kernels)} kernels listed"
            + (f", {errors} did not compile ahead" if errors else "")
            + (f", {len(failed)} helper(s) failed ({'; '.join(failed)})" if failed else ""))
    return note, rows


def main(argv: list[str]) -> int:
    """A helper: ``python -m fluidsim.runner.ahead LIST CLAIMS PROCESS``: imports its kernels'
    modules, waits for CLAIMS/go, then compiles what it claims of the trial's list
    (CLAIMS/list.pkl); prints its rows as JSON."""
    from .parent import die_with_parent

    die_with_parent()
    for kernel in read_list(Path(argv[0])):  # imports only: numba compiles nothing yet
        resolve(kernel["module"], kernel["qualname"])
    guard_cache_writes()
    claims = Path(argv[1])
    while not (claims / "go").exists():
        time.sleep(0.002)
    print(json.dumps(compile_claimed(read_list(claims / LIST_NAME), claims, int(argv[2]))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
