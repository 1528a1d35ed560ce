"""One error body for every error the server gives, each declared in the OpenAPI document:
FastAPI's and Starlette's defaults (unknown path, wrong method) included, a body too large,
the engine down."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.errors import MAX_BODY_BYTES
from backend.settings import Settings


@pytest.fixture(scope="module")
def client(paused_client):
    return paused_client


def is_error_body(r, status: int, code: str) -> dict:
    assert r.status_code == status, r.text
    doc = r.json()
    assert set(doc) == {"ok", "error", "message", "detail"}, doc
    assert doc["ok"] is False and doc["error"] == code and doc["message"], doc
    assert "\n" not in doc["message"]
    return doc


def test_unknown_path_and_wrong_method(client):
    doc = is_error_body(client.get("/api/nope"), 404, "not_found")
    assert doc["message"].startswith("/api/nope")
    r = client.delete("/api/state")
    is_error_body(r, 405, "method_not_allowed")
    assert "GET" in r.headers["allow"]
    is_error_body(client.get("/api/step"), 405, "method_not_allowed")
    is_error_body(client.post("/api/disturbances/x/y"), 404, "not_found")


def test_a_body_too_large_is_413_declared_or_streamed(client):
    big = b'{"depth": 1.0, "pad": "' + b"x" * MAX_BODY_BYTES + b'"}'
    headers = {"content-type": "application/json"}
    is_error_body(client.put("/api/setpoints", content=big, headers=headers), 413, "too_large")

    def chunks():
        yield big[: len(big) // 2]
        yield big[len(big) // 2 :]

    r = client.put("/api/setpoints", content=chunks(), headers=headers)
    is_error_body(r, 413, "too_large")
    assert client.get("/api/setpoints").json()["depth"] == 1.0  # nothing changed


def test_validation_of_a_query_parameter_uses_the_body(client):
    doc = is_error_body(client.get("/api/events?since=-1"), 422, "validation_error")
    assert doc["message"].startswith("since") and doc["detail"][0]["loc"] == ["query", "since"]


def test_the_engine_down_is_503():
    app = create_app(Settings(viewer_port=0, start_paused=True, auto_restart=False))
    with TestClient(app) as c:
        app.state.engine.stop()
        is_error_body(c.post("/api/step", json={"steps": 1}), 503, "unavailable")
        is_error_body(c.get("/api/state"), 503, "unavailable")
        doc = is_error_body(c.get("/healthz"), 503, "unavailable")
        assert "down" in doc["message"]


def test_the_openapi_document_declares_every_error_with_the_one_body(client):
    spec = client.get("/api/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert "HTTPValidationError" not in schemas and "ValidationError" not in schemas
    assert "ErrorBody" in schemas
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            codes = set(op["responses"])
            assert "500" in codes, (method, path)
            if "requestBody" in op:
                assert {"400", "413", "422"} <= codes, (method, path)
            if op.get("parameters"):
                assert "422" in codes, (method, path)
            for code, resp in op["responses"].items():
                if code.startswith(("4", "5")):
                    ref = resp["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorBody"), (method, path, code)
    assert "409" in spec["paths"]["/api/step"]["post"]["responses"]
    assert "404" in spec["paths"]["/api/disturbances/{id}"]["delete"]["responses"]
    assert "503" in spec["paths"]["/api/setpoints"]["put"]["responses"]


def test_an_unexpected_exception_is_500_with_the_body(monkeypatch):
    app = create_app(Settings(viewer_port=0, start_paused=True))
    with TestClient(app, raise_server_exceptions=False) as c:

        async def broken(*args, **kwargs):
            raise RuntimeError("boom")

        monkeypatch.setattr(app.state.engine, "call", broken)
        doc = is_error_body(c.get("/api/arm"), 500, "internal")
        assert "boom" not in doc["message"]  # no internals leak
