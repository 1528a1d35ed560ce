"""`uvms serve`'s start-up: from exec to the first 200 from /healthz, as a user (or a test, or a
browser test's harness) waits for it: `python -m cli serve` on a free port, recording on into a
temporary folder, the 3D view off and on, runs interleaved (off, on, off, on ...); each server
stopped (SIGTERM) before the next starts. /healthz is polled every `POLL_S`.

Where the time goes: the web process's imports and its OpenAPI document (built in a thread
while the physics process starts), the physics process's fork server importing the simulation
beside those imports (backend/subprocs.py), its child building the session, and with the 3D
view viser's start (its imports: trimesh, networkx, scipy.spatial).
Run: .venv/bin/python benchmarks/bench_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

from report import REPO, add_repeat, conditions, footer, spread
from server import free_port

POLL_S = 0.02
TIMEOUT_S = 120.0


def start_s(view: bool) -> float:
    """One server's seconds from exec to /healthz 200 (the 3D view on or off)."""
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="uvms-bench-startup-") as tmp:
        env = {**os.environ, "UVMS_HOST": "127.0.0.1", "UVMS_PORT": str(port),
               "UVMS_VIEWER_PORT": str(free_port()) if view else "0",
               "UVMS_RECORDINGS_DIR": os.path.join(tmp, "recordings"),
               "UVMS_CAMPAIGNS_DIR": os.path.join(tmp, "campaigns")}  # fmt: skip
        began = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "cli", "serve", "--log-level", "warning"], cwd=REPO, env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            while True:
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5):
                        return time.perf_counter() - began
                except OSError:
                    pass
                if proc.poll() is not None or time.perf_counter() - began > TIMEOUT_S:
                    raise SystemExit(f"the server did not start (exit code {proc.poll()})")
                time.sleep(POLL_S)
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_repeat(p, "each start-up time")
    args = p.parse_args()
    print(conditions("bench_startup: uvms serve, exec to /healthz 200", repeat=args.repeat))
    start_s(False)  # untimed: a first start after a change compiles bytecode and numba kernels
    times: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(args.repeat):
        for view in (False, True):
            times[view].append(start_s(view))
    print(f"3D view off: {spread(times[False], '{:.2f}', ' s', name='start_view_off_s')}")
    print(f"3D view on:  {spread(times[True], '{:.2f}', ' s', name='start_view_on_s')}")
    print(footer())


if __name__ == "__main__":
    main()
