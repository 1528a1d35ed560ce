"""What every benchmark prints beside its figures: the conditions it ran under (host, load,
code version, settings), and each figure as the median and range of `--repeat` runs.

A figure from one run on a shared machine says little; the median of several, with their
range, says how far it can be trusted. Comparisons (1 vs 2 workers, one plant vs compare
mode...) are run interleaved (A B A B ...), so that a change of load during the benchmark
falls on both sides alike instead of on one.
"""

from __future__ import annotations

import argparse
import atexit
import os
import platform
import statistics
import sys
import time
from collections.abc import Iterable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

REPEAT = 3  # runs per figure unless `--repeat` says otherwise


def add_repeat(p: argparse.ArgumentParser, what: str = "each figure") -> None:
    """`--repeat N` (default `REPEAT`): the runs `what` is the median and range of."""
    p.add_argument("--repeat", type=_positive, default=REPEAT,
                   help=f"runs of {what}: median and range (default {REPEAT})")  # fmt: skip


def _positive(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def load_average() -> str:
    """The 1, 5 and 15 min load averages (other jobs may share the machine)."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def _proc_cpu() -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, CPU seconds so far) of every process (Linux /proc; {} elsewhere)."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    out: dict[int, tuple[int, float]] = {}
    for entry in Path("/proc").iterdir() if Path("/proc/self/stat").exists() else ():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue  # gone meanwhile
        out[int(entry.name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    return out


def others_cpu(window_s: float = 1.0) -> float | None:
    """Cores used by other processes over the next `window_s`: every process's CPU time but
    this one's, its ancestors' (`make bench`, `run_all.py`) and its descendants'. The load
    average would count the benchmark's own work and the previous benchmark's for a minute
    after (`make bench` runs them back to back), and flagged idle runs as busy. None where
    /proc is not."""
    before = _proc_cpu()
    if not before:
        return None
    time.sleep(window_s)
    after = _proc_cpu()
    mine = {os.getpid()}
    pid = os.getppid()
    while pid > 1 and pid not in mine:  # ancestors
        mine.add(pid)
        pid = after.get(pid, before.get(pid, (1, 0.0)))[0]
    grew = True
    while grew:  # descendants
        grew = False
        for p, (ppid, _) in after.items():
            if ppid in mine and p not in mine and ppid != 1:
                mine.add(p)
                grew = True
    # a process new in the window: all of its time is in it
    used = sum(cpu - before.get(p, (0, 0.0))[1] for p, (_, cpu) in after.items() if p not in mine)
    return max(0.0, used / window_s)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def conditions(title: str, **settings: object) -> str:
    """The header block: what is measured, on which host and code, under which settings."""
    from backend.recording.meta import software_version

    cpus = os.cpu_count() or 0
    lines = [
        f"== {title}",
        f"host: {cpus} CPUs ({_cpu_model()}), {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}; {software_version()}",
        f"started {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}; "
        f"load average {load_average()}",
    ]
    if settings:
        lines.append("settings: " + ", ".join(f"{k.replace('_', '-')}={v}" for k, v in
                                               settings.items()))  # fmt: skip
    others = others_cpu()
    if others is not None:
        lines.append(f"other processes: {others:.2f} cores over 1 s before the start")
    if others is not None and others > 0.25 * cpus:
        lines.append(
            "note: the machine is busy (other processes used more than a quarter of the "
            "CPUs): these figures are not comparable with an idle machine's"
        )
    _RECORD["conditions"].append(lines)  # type: ignore[union-attr]
    return "\n".join(lines)


def spread(values: Iterable[float], fmt: str = "{:.1f}", unit: str = "", name: str = "") -> str:
    """'median (min-max, n runs)' of `values`; one value: 'x (1 run)'. A `name` also records
    the figure for `benchmarks/run_all.py` (`figures()`, and the JSON file it asks for)."""
    xs = sorted(float(v) for v in values)
    if not xs:
        text = "–"
    elif len(xs) == 1:
        text = f"{fmt.format(xs[0])}{unit} (1 run)"
    else:
        lo, hi = fmt.format(xs[0]), fmt.format(xs[-1])
        to = " to " if xs[0] < 0 or lo.startswith("+") else "-"
        text = f"{fmt.format(statistics.median(xs))}{unit} ({lo}{to}{hi}, {len(xs)} runs)"
    if name:
        record(name, xs, unit.strip(), text)
    return text


_RECORD: dict[str, object] = {"conditions": [], "figures": []}


def record(name: str, values: Iterable[float], unit: str = "", text: str = "") -> None:
    """Keep one figure: its runs' values, their median and range, how it was printed."""
    xs = sorted(float(v) for v in values)
    fig = {"name": name, "unit": unit, "runs": len(xs), "values": xs, "text": text}
    if xs:
        fig.update(median=statistics.median(xs), min=xs[0], max=xs[-1])
    _RECORD["figures"].append(fig)  # type: ignore[union-attr]


def figures() -> dict[str, object]:
    """What this process recorded: the conditions it printed and its named figures."""
    return _RECORD


def _write_figures() -> None:
    """At exit, into the file `UVMS_BENCH_FIGURES` names (`run_all.py` sets it), as JSON."""
    out = os.environ.get("UVMS_BENCH_FIGURES")
    if out:
        import json

        Path(out).write_text(json.dumps(_RECORD, indent=1) + "\n")


atexit.register(_write_figures)


def median(values: Iterable[float]) -> float:
    return float(statistics.median(list(values)))


def footer() -> str:
    return f"finished {time.strftime('%H:%M:%S UTC', time.gmtime())}; load average {load_average()}"
