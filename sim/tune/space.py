"""The search space of each controller's gains, declared once: names, bounds and why.

Names are the fields of a channel's gain table as scenario files and the console spell them
(`ChannelSection` for the full plant's `[control.depth]` / `[control.heading]`,
`ReducedGainsSection` for the reduced model's `[gains]`; `lambda` by its alias). `key_of` turns
a name into the dotted campaign key (`control.depth.k1`, `gains.k1`) that campaigns override
(sim/campaign/overrides.py), so a trial is one campaign with the gains in its `[set]`.

Bounds are ranges where the loop is at least plausible, not the paper's values ± a margin; a
trial outside the stable region is recorded as failed (study.py), so the bounds need not be
tight. Sampled on a log scale where the quantity is a rate or a gain spanning decades. Every
bound is checked against every shipped scenario of the kind (and the one being tuned) by
`check_space` before anything runs: a key that names no value, or a bound the scenario's own
validation rejects, is a `TuneError` naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.campaign.overrides import OverrideError, get_path
from sim.control.channel import MODES
from sim.scenario import SCENARIO_DIR, ScenarioError, load_scenario


class TuneError(ValueError):
    """A tuning run cannot start: the message names the key or option at fault."""


@dataclass(frozen=True)
class Param:
    """One gain: its name in the channel's table, [low, high], log sampling, and why."""

    name: str
    low: float
    high: float
    log: bool
    reason: str


# -- the shared ASMC core (41)-(44) and the backstepping surface ----------------------------
_K1 = Param("k1", 0.3, 6.0, True,
            "1/s, bandwidth of the position surface S1; below 0.3 the loop is slower than the "
            "jets' bursts (5-10 s), above 6 it nears the 100 Hz control rate / thruster lag "
            "and amplifies sensor noise")  # fmt: skip
_SMC = (
    Param(
        "m1",
        0.2,
        20.0,
        True,
        "reaching gain on |S|^a; spans a decade either side of the paper's 2.1",
    ),
    Param(
        "m2",
        0.2,
        20.0,
        True,
        "reaching gain on |S|^b; spans a decade either side of the paper's 2.1",
    ),
    Param(
        "a",
        0.2,
        0.95,
        False,
        "exponent below 1 (finite-time near S = 0); at 1 it is linear, near 0 a relay",
    ),
    Param(
        "b",
        1.05,
        2.5,
        False,
        "exponent above 1 (fast far from S = 0); beyond 2.5 the term explodes on a kick",
    ),
    Param(
        "lambda",
        0.01,
        10.0,
        True,
        "adaptation rate of J-hat (42'); three decades around the paper's 0.1; bounded by "
        "the projection to |b| tau_max anyway",
    ),
    Param(
        "eta_plus_gamma",
        0.03,
        3.0,
        True,
        "switching gain eta + gamma: a decade either side of the paper's 0.3",
    ),
    Param(
        "Delta",
        0.01,
        1.0,
        True,
        "boundary layer of sat(S): below 0.01 chattering at 100 Hz, above 1 it is a "
        "linear gain on S",
    ),
    Param("Delta_sigma", 0.01, 1.0, True, "boundary layer of sat(sigma), same reasoning as Delta"),
)
# -- the NDO: dK-hat/dt = f_n (K - K-hat), time constant 1/f_n (erratum 7) ----------------------
_NDO_HOVER = (
    Param("f1", 0.1, 10.0, True, "observer gain on x1: a decade either side of 1"),
    Param(
        "f2",
        0.2,
        20.0,
        True,
        "observer time constant 1/f2 from 5 s (slower than the bursts) to 50 ms (5 control "
        "periods at 100 Hz: explicit Euler stays far from f2 dt = 2)",
    ),
)
_NDO_REDUCED = (
    Param("f1", 0.1, 10.0, True, "observer gain on z: a decade either side of 1"),
    Param("f2", 0.1, 10.0, True, "observer gain on theta: a decade either side of 1"),
    Param(
        "f3", 0.2, 50.0, True, "observer time constant 1/f3 from 5 s to 20 ms (20 steps at 1 kHz)"
    ),
)
_K2 = Param("k2", 0.3, 10.0, True,
            "1/s, bandwidth of the inner (pitch) surface S2 of the reduced model: k1's range, "
            "up to 10 since the inner loop may run faster than the outer")  # fmt: skip
# -- PID, pole placement (sim/control/pid.py): -omega and s^2 + 2 zeta omega s + omega^2 ----
_PID = (
    Param(
        "pid_omega",
        0.2,
        4.0,
        True,
        "rad/s, the closed-loop poles; below 0.2 the integral takes minutes, above 4 the "
        "derivative gain feeds the 100 Hz sensor noise to the thrusters",
    ),
    Param(
        "pid_zeta",
        0.4,
        2.0,
        False,
        "damping of the pole pair; below 0.4 the pair alone overshoots a step by over 25 % "
        "(exp(-pi zeta / sqrt(1 - zeta^2))), above 2 its slow pole is near -omega/(2 zeta), "
        "a loop slower than at zeta = 1 with nothing left to gain in overshoot",
    ),
)

CONTROLLERS = MODES

SPACES: dict[str, dict[str, tuple[Param, ...]]] = {
    "uvms": {
        "pid": _PID,
        "asmc": (_K1, *_SMC),
        "ndo-asmc": (_K1, *_SMC, *_NDO_HOVER),
    },
    "reduced": {
        "asmc": (_K1, _K2, *_SMC),
        "ndo-asmc": (_K1, _K2, *_SMC, *_NDO_REDUCED),
    },
}


def space_of(kind: str, controller: str) -> tuple[Param, ...]:
    """The declared space of `controller` on scenarios of `kind`."""
    if controller not in CONTROLLERS:
        raise TuneError(f"--controller: {controller!r} is not one of {', '.join(CONTROLLERS)}")
    have = SPACES.get(kind, {})
    if controller not in have:
        raise TuneError(
            f"--controller: {kind} scenarios run {', '.join(have) or 'nothing'}, not {controller!r}"
        )
    return have[controller]


def key_of(kind: str, channel: str, name: str) -> str:
    """The dotted campaign key of gain `name` on `channel` (`control.depth.k1`, `gains.k1`)."""
    return f"gains.{name}" if kind == "reduced" else f"control.{channel}.{name}"


def shipped_scenarios(kind: str) -> list[Any]:
    out = []
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        sc = load_scenario(path)
        if sc.kind == kind:
            out.append(sc)
    return out


def check_space(
    space: tuple[Param, ...], scenario: Any, channel: str, extra: dict[str, Any] | None = None
) -> None:
    """Every key of `space` exists in `scenario` and in every shipped scenario of its kind, and
    both bounds (with `extra` applied) pass the scenario's validation; else `TuneError`."""
    from sim.campaign.overrides import set_paths

    for p in space:
        if not p.low < p.high:
            raise TuneError(f"search space: key {p.name!r}: low {p.low} is not below high {p.high}")
        if p.log and p.low <= 0:
            raise TuneError(f"search space: key {p.name!r}: log scale needs low > 0")
    if extra:  # the --set overrides alone first, so that their error is not taken for the bounds'
        try:
            type(scenario).model_validate(set_paths(scenario.model_dump(by_alias=True), extra))
        except (OverrideError, ValueError, ScenarioError) as exc:
            msg = str(exc).splitlines()
            why = next((m.strip() for m in msg[1:] if m.startswith("  ")), msg[0])
            raise TuneError(
                f"--set: the overrides do not validate in scenario {scenario.name}: {why}"
            ) from None
    others = [s for s in shipped_scenarios(scenario.kind) if s.name != scenario.name]
    for sc in [scenario, *others]:
        doc = sc.model_dump(by_alias=True)
        for p in space:
            key = key_of(sc.kind, channel, p.name)
            try:
                get_path(doc, key)
            except OverrideError as exc:
                raise TuneError(
                    f"search space: key {key!r} ({p.name!r}): {exc} (scenario {sc.name})"
                ) from None
        for end in ("low", "high"):
            values = {key_of(sc.kind, channel, p.name): getattr(p, end) for p in space}
            if sc is scenario and extra:
                values.update(extra)
            try:
                type(sc).model_validate(set_paths(doc, values))
            except (OverrideError, ValueError, ScenarioError) as exc:
                raise TuneError(
                    f"search space: the {end} bounds do not validate in scenario {sc.name}: {exc}"
                ) from None
