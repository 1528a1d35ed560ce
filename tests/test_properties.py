"""Property tests: bodies generated for every request schema of the OpenAPI document
(docs/openapi.json), and arbitrary JSON for every body, sent to the console. Whatever arrives:
no 5xx, every rejection in the one error format, and afterwards the physics process is alive
and advancing.

`from_schema` turns the JSON-Schema subset our document uses ($ref, anyOf/oneOf, objects,
arrays and prefixItems, numbers with bounds, strings with lengths and enums, const, null) into a
hypothesis strategy, near the bounds as often as inside them. (hypothesis-jsonschema 0.23.1,
the latest, calls a hypothesis internal that hypothesis 6.17x no longer has.)"""

from __future__ import annotations

import json
import time
from pathlib import Path
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from backend.app import create_app
from backend.settings import Settings

SPEC = json.loads((Path(__file__).resolve().parents[1] / "docs" / "openapi.json").read_text())
SKIP = {"/api/lease", "/api/lease/heartbeat", "/api/engine/restart"}  # tests/test_authority.py
ERROR_KEYS = {"ok", "error", "message", "detail"}
PARAMS = {"channel": st.sampled_from(["depth", "heading", "x"]),
          "id": st.text(min_size=1, max_size=80).filter(lambda s: "/" not in s)}  # fmt: skip


JSON = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False, allow_infinity=False) | st.integers()
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.text(max_size=10), inner, max_size=4),
    max_leaves=12,
)  # fmt: skip


def from_schema(schema: dict, root: dict = SPEC) -> st.SearchStrategy:
    """Values of `schema` (refs into `root`); mostly valid, near the edges."""
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        return st.deferred(lambda: from_schema(root["components"]["schemas"][name], root))
    for key in ("anyOf", "oneOf"):
        if key in schema:
            return st.one_of([from_schema(s, root) for s in schema[key]])
    if "const" in schema:
        return st.just(schema["const"])
    if "enum" in schema:
        return st.sampled_from(schema["enum"])
    typ = schema.get("type")
    if isinstance(typ, list):
        return st.one_of([from_schema({**schema, "type": t}, root) for t in typ])
    if typ == "null":
        return st.none()
    if typ == "boolean":
        return st.booleans()
    if typ in ("number", "integer"):
        lo = schema.get("minimum", schema.get("exclusiveMinimum"))
        hi = schema.get("maximum", schema.get("exclusiveMaximum"))
        if typ == "integer":
            return st.integers(None if lo is None else int(lo), None if hi is None else int(hi))
        edges = [v for v in (lo, hi) if v is not None]
        return st.floats(lo, hi, allow_nan=False, allow_infinity=False) | st.sampled_from(
            edges or [0.0]
        )
    if typ == "string":
        return st.text(min_size=schema.get("minLength", 0), max_size=schema.get("maxLength", 40))
    if typ == "array":
        if "prefixItems" in schema:
            return st.tuples(*(from_schema(s, root) for s in schema["prefixItems"])).map(list)
        items = from_schema(schema.get("items", {}), root)
        return st.lists(items, min_size=schema.get("minItems", 0),
                        max_size=min(schema.get("maxItems", 5), 5))  # fmt: skip
    if typ == "object" or "properties" in schema:
        props = schema.get("properties", {})
        required = set(schema.get("required", ()))
        return st.fixed_dictionaries(
            {k: from_schema(v, root) for k, v in props.items() if k in required},
            optional={k: from_schema(v, root) for k, v in props.items() if k not in required},
        )
    return JSON


def _operations():
    for path, ops in SPEC["paths"].items():
        if path in SKIP:
            continue
        for method, op in ops.items():
            if method in ("get", "head"):
                continue
            schema = (op.get("requestBody") or {}).get("content", {}).get("application/json")
            yield pytest.param(method, path, schema and schema["schema"], id=f"{method} {path}")


OPERATIONS = list(_operations())


@pytest.fixture(scope="module")
def client():
    app = create_app(Settings(viewer_port=0, start_paused=True))
    with TestClient(app) as c:
        yield c
        engine = app.state.engine
        assert engine.condition()[0] == "ok", engine.condition()
        c.post("/api/pause")
        k0 = c.get("/api/state").json()["sim_time"]
        c.put("/api/time-scale", json={"scale": 1.0})
        assert c.post("/api/step", json={"steps": 5}).status_code == 200
        assert c.get("/api/state").json()["sim_time"] > k0  # alive and advancing


def _check(r) -> None:
    assert r.status_code < 500, (r.status_code, r.text[:300])
    if r.status_code >= 400:
        body = r.json()
        assert set(body) == ERROR_KEYS and body["ok"] is False, body
        assert isinstance(body["error"], str) and isinstance(body["message"], str)
        assert "\n" not in body["message"]


def _url(path: str, data: st.DataObject) -> str:
    for name, strat in PARAMS.items():
        if "{" + name + "}" in path:
            path = path.replace("{" + name + "}", quote(data.draw(strat, label=name), safe=""))
    return path


@pytest.mark.parametrize(("method", "path", "schema"), OPERATIONS)
@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.filter_too_much])  # fmt: skip
@given(data=st.data())
def test_any_body_for_any_operation_is_answered_without_a_5xx(client, method, path, schema, data):
    url = _url(path, data)
    if schema is not None and data.draw(st.booleans(), label="schema-valid"):
        body = data.draw(from_schema(schema), label="body")
    else:
        body = data.draw(JSON, label="body")
    r = client.request(method.upper(), url, json=body)
    _check(r)
    if r.status_code == 200 and path == "/api/time-scale":
        client.put("/api/time-scale", json={"scale": 1.0})  # keep the machine's CPU for others


def test_the_physics_process_is_alive_and_advancing_after_the_storm(client):
    c = client
    c.post("/api/start")
    t0 = c.get("/api/state").json()["sim_time"]
    end = time.monotonic() + 20
    while c.get("/api/state").json()["sim_time"] <= t0 + 0.1:
        assert time.monotonic() < end, "sim time did not advance"
        time.sleep(0.05)
    assert c.get("/healthz").status_code == 200
    c.post("/api/pause")
