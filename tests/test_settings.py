"""Every setting in one place (`backend.settings`): docs/api.md's table, `uvms serve --help`
and docker-compose.yml are held to it, and each default, written as the table writes it, is
what the environment gives."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from backend.settings import (
    CampaignSettings,
    EnvSettings,
    PolicySettings,
    Settings,
    markdown_table,
)

ROOT = Path(__file__).resolve().parents[1]
MODELS: tuple[type[EnvSettings], ...] = (Settings, CampaignSettings, PolicySettings)
ROWS = [row for model in MODELS for row in model.table()]


def test_every_setting_is_a_uvms_variable_with_a_description():
    names = [var for var, _, _ in ROWS]
    assert len(names) == len(set(names))
    assert all(re.fullmatch(r"UVMS_[A-Z_]+", n) for n in names), names
    assert all(what for _, _, what in ROWS)
    assert "UVMS_FAILSAFE_ACTION" in names and "UVMS_CAMPAIGN_WORKERS" in names


def test_the_docs_table_is_the_settings():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    table = markdown_table(*MODELS)
    assert table in text, "docs/api.md's settings table is stale; it should read:\n" + table


def test_serve_help_lists_every_setting_with_its_default():
    out = subprocess.run(
        [sys.executable, "-m", "cli", "serve", "--help"], cwd=ROOT, capture_output=True,
        text=True, check=True, timeout=120,
    ).stdout  # fmt: skip
    listed = dict(re.findall(r"^\s+(UVMS_[A-Z_]+)\s+(\S+)\s*$", out, re.M))
    assert listed == {var: default for var, default, _ in ROWS}


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_each_default_as_written_is_what_the_environment_gives(model):
    base = model.from_env({})
    for name in model.model_fields:
        var = model.env_name(name)
        text = dict((v, d) for v, d, _ in model.table())[var]
        if text == "-":
            continue
        assert getattr(model.from_env({var: text}), name) == getattr(base, name), var


def test_each_variable_is_read():
    """A value in the environment reaches its field (not only the defaults line up)."""
    env = {"UVMS_STALL_S": "5", "UVMS_FAILSAFE_ACTION": "surface",
           "UVMS_ALLOWED_HOSTS": "a.lan, b.lan", "UVMS_START_PAUSED": "1"}  # fmt: skip
    s = Settings.from_env(env)
    assert (s.stall_s, s.failsafe_action, s.allowed_hosts, s.start_paused) == (
        5.0, "surface", ("a.lan", "b.lan"), True)  # fmt: skip
    with pytest.raises(ValueError, match="UVMS_FAILSAFE_ACTION"):
        Settings.from_env({"UVMS_FAILSAFE_ACTION": "panic"})


def test_compose_sets_only_known_settings_to_valid_values():
    text = (ROOT / "docker-compose.yml").read_text(encoding="utf-8")
    env = dict(re.findall(r"^\s+(UVMS_[A-Z_]+):\s*\"?([^\"\n]*)\"?\s*$", text, re.M))
    assert env, "docker-compose.yml sets no UVMS_ variable (the parser missed them?)"
    known = {var for var, _, _ in ROWS}
    assert set(env) <= known, f"unknown settings in docker-compose.yml: {set(env) - known}"
    for model in MODELS:
        mine = {k: v for k, v in env.items() if k in {var for var, _, _ in model.table()}}
        model.from_env(mine)  # valid values (a bad one raises naming the variable)
