"""Train a small policy on uvms/Hover-v0 with Stable-Baselines3, save it, and evaluate it
against PID, ASMC and NDO-ASMC on the same seeds (the campaign engine's summary).

Offline (no console, no server); needs the optional extra `learn` and is never run by
`make test`:

    pip install -e '.[learn]'
    python examples/train_sb3.py [--scenario pool-depth] [--timesteps 200000] \
        [--train-duration 30] [--seeds 5] [--out out/sb3]

Trains PPO (an MLP, SB3's defaults) on episodes of `--train-duration` simulated seconds of the
scenario (seeds drawn by the env's generator from `--seed`), saves `OUT/ppo-SCENARIO.zip`, then
runs `uvms evaluate OUT/ppo-SCENARIO.zip SCENARIO --seeds N` (sim/envs/evaluate.py) over the
whole scenario: the learned policy and the three baselines on seeds 0..N-1, written to OUT/ and
printed. Prints the wall time of training and of evaluation.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sim.campaign.summary import summary_markdown, write_summary
from sim.envs.evaluate import evaluate
from sim.envs.hover import HoverEnv
from sim.scenario import load_scenario


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="pool-depth", help="shipped name or TOML file")
    p.add_argument("--timesteps", type=int, default=200_000, help="env steps of training")
    p.add_argument("--train-duration", type=float, default=30.0, help="training episode, s")
    p.add_argument("--seeds", type=int, default=5, help="evaluation seeds 0..N-1")
    p.add_argument("--seed", type=int, default=1000, help="training seed (env and PPO)")
    p.add_argument("--out", default="out/sb3")
    args = p.parse_args()
    try:
        from stable_baselines3 import PPO
    except ImportError:
        raise SystemExit("needs the optional extra: pip install -e '.[learn]'") from None

    sc = load_scenario(args.scenario)
    train_sc = sc.model_copy(
        update={"simulation": sc.simulation.model_copy(update={"duration": args.train_duration})}
    )
    env = HoverEnv(train_sc)
    env.reset(seed=args.seed)  # later episodes: seeds drawn from the env's generator
    model = PPO("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"ppo-{Path(args.scenario).stem}.zip"
    model.save(str(path))
    print(f"trained PPO for {args.timesteps} env steps in {train_s:.0f} s; saved {path}")

    t0 = time.perf_counter()
    doc, _ = evaluate(str(path), args.scenario, args.seeds, algo="PPO")
    eval_s = time.perf_counter() - t0
    write_summary(doc, out)
    print(summary_markdown(doc), end="")
    print(f"\nevaluated {args.seeds} seeds x 4 controllers in {eval_s:.0f} s; wrote {out}")


if __name__ == "__main__":
    main()
