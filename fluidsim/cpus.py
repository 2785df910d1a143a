"""How many CPUs this process may use: its affinity mask and its cgroup's CPU quota, not
os.cpu_count() (a 4-CPU job on a 64-core node must not start 64 numba threads). No numba here."""
from __future__ import annotations

import functools
import math
import os
from pathlib import Path


def _cgroup_quota(root: Path = Path("/sys/fs/cgroup")) -> float | None:
    """CPUs the cgroup's quota allows (cgroup v2 cpu.max, or v1 cfs_quota_us / cfs_period_us), or None."""
    try:
        quota, period = (root / "cpu.max").read_text().split()[:2]
        if quota != "max" and float(period) > 0:
            return float(quota) / float(period)
        return None
    except (OSError, ValueError):
        pass
    try:
        quota = float((root / "cpu" / "cpu.cfs_quota_us").read_text())
        period = float((root / "cpu" / "cpu.cfs_period_us").read_text())
        return quota / period if quota > 0 and period > 0 else None
    except (OSError, ValueError):
        return None


def usable_cpus(root: Path = Path("/sys/fs/cgroup")) -> tuple[int, str]:
    """(CPUs, why): the CPUs in this process's affinity mask, capped by the cgroup's quota (rounded up)."""
    try:
        affinity = len(os.sched_getaffinity(0))
        why = f"{affinity} CPU(s) in this process's affinity mask"
    except (AttributeError, OSError):
        affinity = os.cpu_count() or 1
        why = f"{affinity} CPU(s) (os.cpu_count(); no affinity mask on this system)"
    quota = _cgroup_quota(root)
    if quota is not None and math.ceil(quota) < affinity:
        return max(1, math.ceil(quota)), f"{why}, capped by the cgroup's CPU quota of {quota:g}"
    return max(1, affinity), why


def resolve_threads(threads, slots: int = 1) -> tuple[int, str]:
    """(numba threads, why) for a config's ``threads``: a number is kept; auto (or null) is the
    usable CPUs divided among the ``slots`` trials this machine runs at once."""
    if isinstance(threads, int):
        return threads, "set in the config"
    cpus, why = usable_cpus()
    share = max(1, cpus // max(slots, 1))
    return share, f"auto: {why}" + (f", shared by {slots} trials at once" if slots > 1 else "")


def model_from_cpuinfo(text: str) -> str | None:
    """The first processor's model name in /proc/cpuinfo's text, with its family, model and
    stepping where the file gives them: a VM's name can be generic ("AMD EPYC", "Intel(R) Xeon(R)
    Processor") for CPUs of different generations, which time the same code differently (a Zen 3
    host ran the essay's wavefront 1.16x the plain loop at 1024^2 where an earlier "AMD EPYC" ran
    it 0.89x), so the name alone must not key the schedule's wisdom or label a figure."""
    fields: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if fields:
                break  # the first processor's block only
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip().lower(), value.strip())
    name = fields.get("model name")
    if not name:
        return None
    ids = [f"{key} {fields[key]}" for key in ("cpu family", "model", "stepping") if fields.get(key)]
    return f"{name} ({', '.join(ids)})" if ids else name


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model as /proc/cpuinfo gives it (model_from_cpuinfo: the name with family, model
    and stepping), else the platform's processor or machine: the name figures and the schedule's
    wisdom are kept under."""
    try:
        found = model_from_cpuinfo(Path("/proc/cpuinfo").read_text())
        if found:
            return found
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()
