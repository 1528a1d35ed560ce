"""A policy of `HoverEnv` evaluated as a campaign evaluates a controller: one run per seed, the
same rows (sim/campaign/runs.py), the same summary (sim/campaign/summary.py), beside the paper's
controllers run by the campaign engine itself on the same seeds (`uvms evaluate`).

A policy is given as ``module:callable`` (called with the env, it returns the policy, a callable
observation → action: the classes of policies.py are such callables) or as a saved
Stable-Baselines3 model (``.zip``; needs the optional extra ``learn``). A policy run is a whole
scenario, as a campaign run is: loss-of-control alerts do not end it (`terminate_on_loss=False`),
a non-finite state or a policy that raises makes the row ``failed``.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.plan import Plan, RunSpec, build_plan
from sim.campaign.runs import _quiet, base_row, failed_row, flatten, run_task
from sim.campaign.spec import Campaign
from sim.campaign.summary import build_summary
from sim.control.channel import MODES
from sim.envs.hover import HoverEnv

Policy = Callable[[np.ndarray], Any]
PolicyFactory = Callable[[HoverEnv], Policy]

DEFAULT_METRICS = (
    "depth_error_rms_m", "depth_error_band95_m", "heading_error_rms_deg",
    "heading_error_band95_deg", "saturation_fraction", "thrust_variation_N",
)  # fmt: skip


def load_policy(spec: str, algo: str = "PPO") -> tuple[str, PolicyFactory]:
    """(label, factory) of ``module:callable`` or of a saved SB3 model file (``algo``: its
    Stable-Baselines3 class). ValueError saying what is wrong otherwise."""
    path = Path(spec)
    if path.suffix == ".zip" or path.is_file():
        if not path.is_file():
            raise ValueError(f"policy file {spec!r} does not exist")
        try:
            sb3 = importlib.import_module("stable_baselines3")
        except ImportError:
            raise ValueError(
                "a saved Stable-Baselines3 model needs the optional extra: pip install "
                "'uvms-console[learn]'"
            ) from None
        cls = getattr(sb3, algo, None)
        if cls is None:
            raise ValueError(f"stable_baselines3 has no algorithm {algo!r}")
        model = cls.load(str(path), device="cpu")

        def sb3_factory(env: HoverEnv) -> Policy:
            return lambda obs: model.predict(obs, deterministic=True)[0]

        return _label(path.stem), sb3_factory
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"policy {spec!r}: give module:callable or a saved model (.zip)")
    try:
        obj = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"policy {spec!r}: {exc}") from None
    if not callable(obj):
        raise ValueError(f"policy {spec!r} is not callable")
    return _label(name), obj


def _label(name: str) -> str:
    """A controller label for the rows: the name, kept apart from the built-in modes."""
    label = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-").lower() or "policy"
    return f"policy-{label}" if label in MODES else label


def run_policy(
    r: RunSpec, factory: PolicyFactory, keep: tuple[str, ...] = (), **env_kwargs: Any
) -> dict[str, Any]:
    """One campaign row: `r`'s scenario and seed run to its end with the policy acting."""
    if r.error is not None:
        return failed_row(r, r.error)
    t0 = time.perf_counter()
    try:
        with _quiet():
            env = HoverEnv(r.scenario, record=True, terminate_on_loss=False, **env_kwargs)
            policy = factory(env)
            obs, _ = env.reset(seed=r.seed)
            done = False
            info: dict[str, Any] = {}
            while not done:
                obs, _, term, trunc, info = env.step(policy(obs))
                done = term or trunc
            if info.get("diverged"):
                return failed_row(
                    r, f"diverged: non-finite state at t = {info['t_s']:.3f} s",
                    time.perf_counter() - t0,
                )  # fmt: skip
            m = flatten(env.episode_metrics(), keep)
    except Exception as exc:  # the policy or the plant raised: the row says so
        return failed_row(r, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    return {**base_row(r), "status": "ok", "reason": "", "wall_s": time.perf_counter() - t0, **m}


def evaluate(
    spec: str,
    scenario: str,
    seeds: int,
    baselines: Sequence[str] = MODES,
    metrics: Sequence[str] = DEFAULT_METRICS,
    algo: str = "PPO",
    **env_kwargs: Any,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(summary document, rows): the policy and the `baselines` on seeds 0..seeds−1."""
    label, factory = load_policy(spec, algo)
    name = re.sub(r"[^A-Za-z0-9_.-]+", "-", f"evaluate-{label}")
    src = Path(scenario).resolve() if Path(scenario).is_file() else None
    ctls = [c for c in baselines if c in MODES] or [MODES[-1]]
    campaign = Campaign(
        name=name,
        description=f"policy {spec} beside {', '.join(baselines) or 'no baseline'}",
        scenarios=[str(src) if src else scenario],
        controllers=ctls,
        metrics=list(metrics),
    )
    plan = build_plan(campaign, src or Path("evaluate.toml"), seeds)
    keep = tuple(metrics)
    rows: list[dict[str, Any]] = []
    policy_runs = [r for r in plan.runs if r.controller == ctls[0]]
    for r in policy_runs:
        pr = dataclasses.replace(r, controller=label, run_id=r.run_id.replace(ctls[0], label, 1))
        rows.append(run_policy(pr, factory, keep, **env_kwargs))
    for task in plan.tasks([r for r in plan.runs if r.controller in baselines]):
        rows.extend(run_task(task))
    shown = Plan(
        campaign.model_copy(update={"controllers": [label, *baselines]}),
        plan.source, plan.campaign_id, plan.scenarios, plan.runs,
    )  # fmt: skip
    return build_summary(rows, shown, len(rows)), rows
