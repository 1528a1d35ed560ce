"""Every controller gain and loss-of-control threshold the page edits carries a title and a
unit in its schema (sim.schema.unit), one per hover channel where depth's and heading's
differ: the page labels its fields from these (frontend/src/panels/gains.ts, fieldLabel)."""

from __future__ import annotations

import pytest

from backend.commands import AlertsBody, GainsBody
from sim.control.channel import CHANNELS
from sim.uvms.config import ChannelSection


@pytest.mark.parametrize("model", [GainsBody, AlertsBody], ids=lambda m: m.__name__)
def test_every_editable_field_has_a_title_and_a_unit(model):
    props = model.model_json_schema()["properties"]
    assert props
    for name, prop in props.items():
        default_title = name.replace("_", " ").title()
        assert prop.get("title") and prop["title"] != default_title, name
        assert "unit" in prop, f"{name} has no unit"
        u = prop["unit"]
        if isinstance(u, dict):
            assert set(u) == set(CHANNELS), name
            assert all(isinstance(x, str) and x for x in u.values()), name
        else:
            assert isinstance(u, str) and u, name


def test_channel_units_follow_the_control_law():
    """Spot checks against the laws (sim/control/smc.py, observer.py, channel.py): S₂ = ė + k₁e,
    dĴ/dt = λσ with Ĵ an acceleration, (η+γ) sat(σ, Δσ) an acceleration, K̂ = m + f₁x₁ + f₂x₂."""
    props = ChannelSection.model_json_schema()["properties"]
    unit = {k: v["unit"] for k, v in props.items()}
    assert unit["k1"] == "1/s"
    assert unit["lambda"] == "1/s²"
    assert unit["eta_plus_gamma"] == {"depth": "m/s²", "heading": "rad/s²"}
    assert unit["Delta"] == unit["Delta_sigma"] == {"depth": "m/s", "heading": "rad/s"}
    assert (unit["f1"], unit["f2"]) == ("1/s²", "1/s")
    assert unit["tau_max"] == {"depth": "N", "heading": "N*m"}
    assert unit["ramp_rate"] == {"depth": "m/s", "heading": "deg/s"}  # degrees in the file
    assert unit["a"] == unit["b"] == unit["pid_zeta"] == "1"
