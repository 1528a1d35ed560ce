"""The paper's disturbance against ASMC and NDO-ASMC on a live console, from a script.

    uvms serve &                      # in another terminal: it prints the tokens
    python examples/paper_disturbance.py --token PILOT_TOKEN [--url http://127.0.0.1:8000] \
        [--duration 20]               # or UVMS_TOKEN=PILOT_TOKEN in the environment

For each controller: load the scenario (default `pool-depth`, its water jets cleared so the
paper's load acts alone), set both hover channels to the controller, inject the paper's
k(t) = 5 sin(0.1 t) + 6 cos(0.3 t) as a heave force (body Z, N) for `--duration` seconds from
t = `--onset`, run as fast as the server can (`--scale`, default as fast as possible), read the
telemetry, and print, over the disturbance window: the RMS and largest depth error (depth minus
its shaped reference), and the RMS error of the observer's load estimate k_hat against the true
load k_true (ASMC has no observer: its k_hat stays 0, so its "estimate error" is the load).
A marker notes each controller's run in the recorded session (when the server records). The
server is left running (or paused) at the time scale it had.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.client import Console, ConsoleError

PAPER_LOAD = "5*sin(0.1*t) + 6*cos(0.3*t)"
CONTROLLERS = ("asmc", "ndo-asmc")


def run_one(c: Console, mode: str, args: argparse.Namespace) -> dict[str, float]:
    c.load_scenario(args.scenario)
    c.pause()
    c.clear_disturbances()
    for channel in ("depth", "heading"):
        c.set_controller(channel, mode)
    t_on, t_off = args.onset, args.onset + args.duration
    c.add_disturbance("time_function", id="paper-load", expression=PAPER_LOAD, axis="Z",
                      frame="body", t_on=t_on, t_off=t_off)  # fmt: skip
    c.set_time_scale(args.scale)
    c.start()
    tel = c.telemetry(until_sim_time=t_off + args.tail, rate=args.rate)
    c.pause()
    _marker(c, f"{mode}: paper load {t_on:g}-{t_off:g} s")
    win = tel.window(t_on, t_off)
    if len(win) < 5:
        raise SystemExit(f"{mode}: only {len(win)} frames in the disturbance window")
    err = win["depth_error_m"][:, 0]
    k_err = win["k_hat_depth_N"][:, 0] - win["k_true_depth_N"][:, 0]
    return {
        "frames": len(win),
        "rms_depth_error_m": float(np.sqrt(np.mean(err**2))),
        "max_depth_error_m": float(np.max(np.abs(err))),
        "rms_estimate_error_N": float(np.sqrt(np.mean(k_err**2))),
        "peak_load_N": float(np.max(np.abs(win["k_true_depth_N"][:, 0]))),
    }


def _marker(c: Console, note: str) -> None:
    try:
        c.marker(note)
    except ConsoleError as exc:
        if exc.status not in (404, 409):  # no recorder on this server, or not recording
            raise


def table(results: dict[str, dict[str, float]]) -> str:
    cols = ("rms_depth_error_m", "max_depth_error_m", "rms_estimate_error_N", "peak_load_N",
            "frames")  # fmt: skip
    lines = ["controller  " + "  ".join(f"{c:>20}" for c in cols)]
    for mode, r in results.items():
        lines.append(f"{mode:10}  " + "  ".join(f"{r[c]:>20.4g}" for c in cols))
    a, n = results.get("asmc"), results.get("ndo-asmc")
    if a and n and n["rms_depth_error_m"] > 0:
        ratio = a["rms_depth_error_m"] / n["rms_depth_error_m"]
        lines.append(f"RMS depth error, ASMC / NDO-ASMC: {ratio:.2f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--url", default="http://127.0.0.1:8000")
    p.add_argument("--token", default=None, help="pilot token (default: $UVMS_TOKEN)")
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--onset", type=float, default=5.0, help="disturbance on at this sim time")
    p.add_argument("--duration", type=float, default=20.0, help="disturbance length, s")
    p.add_argument("--tail", type=float, default=2.0, help="run this long after it, s")
    p.add_argument("--scale", type=float, default=None, help="time scale (default: fastest)")
    p.add_argument("--rate", type=float, default=None, help="telemetry rate, Hz")
    args = p.parse_args(argv)
    c = Console(args.url, token=args.token, name="paper_disturbance")
    try:
        with c:  # takes the pilot's lease, renews it, gives it back
            before = c.state()
            try:
                results = {mode: run_one(c, mode, args) for mode in CONTROLLERS}
            finally:  # the server as the script found it: its time scale, running or not
                c.set_time_scale(before["time_scale"])
                if before["running"]:
                    c.start()
    except ConsoleError as exc:
        print(f"paper_disturbance: {exc}", file=sys.stderr)
        return 1
    print(f"paper load k(t) = {PAPER_LOAD} N on body Z, {args.onset:g} to "
          f"{args.onset + args.duration:g} s, scenario {args.scenario}")  # fmt: skip
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
