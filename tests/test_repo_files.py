"""Files that no engine runs here: the compose file and Dockerfile stay correct by reading."""

from __future__ import annotations

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_compose_file_parses_and_builds_this_repo():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    svc = compose["services"]["uvms"]
    assert svc["build"]["context"] == "."
    assert (ROOT / svc["build"]["dockerfile"]).is_file()
    for mapping in svc["ports"]:
        host, _, container = mapping.rpartition(":")
        assert host.startswith("127.0.0.1:") and container.isdigit()


def test_dockerfile_installs_the_packages_it_copies():
    text = (ROOT / "Dockerfile").read_text()
    assert text.startswith("# ") and "FROM python:3.11" in text
    for pkg in ("sim", "backend"):
        assert f"COPY {pkg} ./{pkg}" in text and (ROOT / pkg).is_dir()


def test_readme_opens_with_the_two_commands():
    head = (ROOT / "README.md").read_text().split("## ")[0]
    assert "make run" in head and "make test" in head
    assert "make test" in (ROOT / ".ci" / "run").read_text()
