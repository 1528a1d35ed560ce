"""Files that no engine runs here: the compose file and Dockerfile stay correct by reading."""

from __future__ import annotations

import shutil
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
        assert host.startswith("127.0.0.1:") and container.replace("-", "").isdigit()
    assert {m.rpartition(":")[2] for m in svc["ports"]} == {"8000", "8080", "8081-8084"}
    # the replay views listen on the ports that are mapped
    assert svc["environment"]["UVMS_REPLAY_VIEW_PORTS"] == "8081-8084"
    assert svc["environment"]["UVMS_SCENARIO"] in {
        p.stem for p in (ROOT / "sim/scenarios").glob("*.toml")
    }


def test_compose_dask_pair_runs_this_image_and_points_workers_at_the_scheduler():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = compose["services"]
    image = services["uvms"]["image"]
    sched, worker = services["dask-scheduler"], services["dask-worker"]
    assert sched["image"] == worker["image"] == image  # workers import the project
    assert sched["command"][:2] == ["dask", "scheduler"]
    port = sched["command"][sched["command"].index("--port") + 1]
    assert f"127.0.0.1:{port}:{port}" in sched["ports"]
    assert all(m.startswith("127.0.0.1:") for m in sched["ports"])
    assert worker["command"][:3] == ["dask", "worker", f"tcp://dask-scheduler:{port}"]
    assert worker["command"][worker["command"].index("--nthreads") + 1] == "1"
    assert "dask-scheduler" in worker["depends_on"]
    # the client side: the documented command parses with the CLI as it is
    from cli.main import build_parser

    args = build_parser().parse_args(
        ["campaign", "pool", "--out", "out/pool", "--scheduler", f"tcp://dask-scheduler:{port}"]
    )
    assert args.scheduler.endswith(f":{port}") and args.func.__name__ == "cmd_campaign"
    text = (ROOT / "docker-compose.yml").read_text()
    assert f"--scheduler tcp://dask-scheduler:{port}" in text
    assert (ROOT / ".venv" / "bin" / "dask").exists() or shutil.which("dask")


def test_dockerfile_installs_the_packages_it_copies():
    text = (ROOT / "Dockerfile").read_text()
    assert text.startswith("# ") and "FROM python:3.11" in text and "FROM node:20" in text
    for pkg in ("sim", "backend"):
        assert f"COPY {pkg} ./{pkg}" in text and (ROOT / pkg).is_dir()
    # the backend serves frontend/dist from beside its package: editable install, dist copied
    assert "pip install --no-cache-dir -e ." in text
    assert "COPY --from=dashboard /app/frontend/dist ./frontend/dist" in text
    assert (ROOT / "frontend" / "package-lock.json").is_file()
    assert 'CMD ["uvms", "serve"]' in text


def test_readme_opens_with_the_two_commands():
    head = (ROOT / "README.md").read_text().split("## ")[0]
    assert "make run" in head and "make test" in head
    assert "make test" in (ROOT / ".ci" / "run").read_text()
