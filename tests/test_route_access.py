"""Who may call each route: every route of the app declares its `Access` (role, lease, rate
budget; `backend.routes.deps.access`), held here against one table, and each is called to show
the declaration is what the server does: no token 401, a viewer's token 403 where a pilot's is
needed (a pilot's where an admin's is), a pilot without the lease 409 where the lease is needed
and never "lease" where it is not, an exhausted budget 429 only where the route counts."""

from __future__ import annotations

import pytest
from fastapi.routing import APIRoute, APIWebSocketRoute
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.auth import RateLimiter, Role
from backend.routes.deps import COMMANDS, VIEWS, access_of
from backend.settings import Settings

PILOT, VIEWER, ADMIN = "pilot-token-route", "viewer-token-route", "admin-token-route"
TOKEN = {Role.VIEWER: VIEWER, Role.PILOT: PILOT, Role.ADMIN: ADMIN}

V, P, A = Role.VIEWER, Role.PILOT, Role.ADMIN
# (method, path): (least role or None for anyone, lease needed, rate budget)
EXPECTED = {
    ("GET", "/healthz"): (None, False, None),
    ("GET", "/metrics"): (None, False, None),
    ("GET", "/api/capabilities"): (None, False, None),
    ("GET", "/api/campaigns/{id}/figures/{name}"): (None, False, None),
    ("GET", "/api/tunings/{id}/figure"): (None, False, None),
    ("GET", "/api/state"): (V, False, None),
    ("GET", "/api/events"): (V, False, None),
    ("GET", "/api/setpoints"): (V, False, None),
    ("GET", "/api/controllers"): (V, False, None),
    ("GET", "/api/alerts"): (V, False, None),
    ("GET", "/api/disturbances"): (V, False, None),
    ("GET", "/api/arm"): (V, False, None),
    ("GET", "/api/scenarios"): (V, False, None),
    ("GET", "/api/clients"): (V, False, None),
    ("GET", "/api/recording"): (V, False, None),
    ("GET", "/api/sessions"): (V, False, None),
    ("GET", "/api/sessions/{sid}"): (V, False, None),
    ("GET", "/api/sessions/{sid}/events"): (V, False, None),
    ("GET", "/api/sessions/{sid}/export"): (V, False, None),
    ("GET", "/api/sessions/{sid}/replay"): (V, False, None),
    ("GET", "/api/lease"): (V, False, None),
    ("GET", "/api/campaigns"): (V, False, None),
    ("GET", "/api/campaigns/shipped"): (V, False, None),
    ("GET", "/api/tunings"): (V, False, None),
    ("GET", "/api/tunings/{id}"): (V, False, None),
    ("GET", "/api/tunings/{id}/gains/{name}"): (V, False, None),
    ("GET", "/api/campaigns/{id}"): (V, False, None),
    ("GET", "/api/viewer/scene"): (V, False, None),
    ("GET", "/api/replay/views"): (V, False, None),
    ("GET", "/api/replay/views/{id}"): (V, False, None),
    ("GET", "/api/replay/views/{id}/scene"): (V, False, None),
    ("POST", "/api/replay/views"): (V, False, VIEWS),
    ("PUT", "/api/replay/views/{id}"): (V, False, VIEWS),
    ("DELETE", "/api/replay/views/{id}"): (V, False, VIEWS),
    ("POST", "/api/start"): (P, True, COMMANDS),
    ("POST", "/api/pause"): (P, True, COMMANDS),
    ("POST", "/api/reset"): (P, True, COMMANDS),
    ("POST", "/api/step"): (P, True, COMMANDS),
    ("PUT", "/api/time-scale"): (P, True, COMMANDS),
    ("PUT", "/api/setpoints"): (P, True, COMMANDS),
    ("PUT", "/api/controllers/{channel}"): (P, True, COMMANDS),
    ("PUT", "/api/controllers/{channel}/gains"): (P, True, COMMANDS),
    ("PUT", "/api/alerts"): (P, True, COMMANDS),
    ("POST", "/api/disturbances"): (P, True, COMMANDS),
    ("DELETE", "/api/disturbances/{id}"): (P, True, COMMANDS),
    ("DELETE", "/api/disturbances"): (P, True, COMMANDS),
    ("PUT", "/api/arm"): (P, True, COMMANDS),
    ("POST", "/api/arm/preset"): (P, True, COMMANDS),
    ("POST", "/api/scenarios/load"): (P, True, COMMANDS),
    ("PUT", "/api/compare"): (P, True, COMMANDS),
    ("PUT", "/api/policy"): (P, True, COMMANDS),
    ("DELETE", "/api/policy"): (P, True, COMMANDS),
    ("PUT", "/api/recording"): (P, True, COMMANDS),
    ("POST", "/api/recording/markers"): (P, False, COMMANDS),
    ("PATCH", "/api/sessions/{sid}"): (P, False, COMMANDS),
    ("POST", "/api/campaigns"): (P, False, COMMANDS),
    ("POST", "/api/campaigns/{id}/stop"): (P, False, COMMANDS),
    ("POST", "/api/lease"): (P, False, None),  # the lease's own routes check it themselves
    ("POST", "/api/lease/heartbeat"): (P, False, None),
    ("DELETE", "/api/lease"): (P, False, None),
    ("DELETE", "/api/sessions/{sid}"): (A, False, COMMANDS),
    ("POST", "/api/engine/restart"): (A, False, COMMANDS),
}
WEBSOCKETS = {"/ws/telemetry": V}  # checks its `?token=` itself (no headers on a websocket)
# the lease's own routes that act on the lease: the handler refuses a lease not held (409)
ACTS_ON_LEASE = {("POST", "/api/lease/heartbeat"), ("DELETE", "/api/lease")}
NOT_API = {"/api/{rest:path}", "/"}  # the /api 404/405 fallback, the dashboard's index


def app_routes(app) -> list:
    """Every route of the app, through the routers it includes."""
    try:
        from fastapi.routing import iter_route_contexts  # FastAPI that includes lazily
    except ImportError:
        return list(app.routes)
    return [c.original_route for c in iter_route_contexts(app.routes)]


def api_routes(app) -> dict[tuple[str, str], APIRoute]:
    out = {}
    for route in app_routes(app):
        if isinstance(route, APIRoute) and route.path not in NOT_API:
            for method in route.methods - {"HEAD"}:
                out[(method, route.path)] = route
    return out


def concrete(path: str) -> str:
    for name, value in (("{channel}", "depth"), ("{id}", "x"), ("{sid}", "x"),
                        ("{name}", "x.png")):  # fmt: skip
        path = path.replace(name, value)
    return path


@pytest.fixture(scope="module")
def client():
    settings = Settings(viewer_port=0, start_paused=True, pilot_token=PILOT,
                        viewer_token=VIEWER, admin_token=ADMIN)  # fmt: skip
    with TestClient(create_app(settings)) as c:
        c.headers.pop("Authorization", None)  # the conftest's admin token and lease: anybody
        c.headers.pop("X-Lease", None)
        c.app.state.engine.authority.holder = None
        yield c


def call(c: TestClient, method: str, path: str, token: str | None, lease: str | None = None):
    headers = {} if token is None else {"Authorization": f"Bearer {token}"}
    if lease is not None:
        headers["X-Lease"] = lease
    body = {} if method != "GET" else None
    return c.request(method, concrete(path), json=body, headers=headers)


def test_every_route_declares_the_access_of_the_table(client):
    routes = api_routes(client.app)
    assert set(routes) == set(EXPECTED), (
        f"not in the table: {sorted(set(routes) - set(EXPECTED))}; "
        f"no longer routes: {sorted(set(EXPECTED) - set(routes))}"
    )
    for key, route in routes.items():
        declared = access_of(route)
        assert declared is not None, f"{key}: declares no access (deps.access)"
        assert (declared.role, declared.lease, declared.budget) == EXPECTED[key], key
    sockets = {r.path for r in app_routes(client.app) if isinstance(r, APIWebSocketRoute)}
    assert sockets == set(WEBSOCKETS)


@pytest.mark.parametrize("key", sorted(EXPECTED), ids=lambda k: f"{k[0]} {k[1]}")
def test_calling_the_route_does_what_it_declares(client, key):
    method, path = key
    role, lease, _ = EXPECTED[key]
    bare = call(client, method, path, None)
    if role is None:
        assert bare.status_code not in (401, 403), (key, bare.text)
        return
    assert bare.status_code == 401, (key, bare.text)
    assert bare.json()["error"] == "unauthorized"
    below = {Role.PILOT: VIEWER, Role.ADMIN: PILOT}.get(role)
    if below is not None:
        r = call(client, method, path, below)
        assert r.status_code == 403, (key, r.text)
        assert f"needs {role}" in r.json()["message"]
    if role is not Role.VIEWER:
        r = call(client, method, path, TOKEN[role])  # the role, no lease
        lease_refusal = r.status_code == 409 and r.json()["message"].startswith("lease:")
        assert lease_refusal == (lease or key in ACTS_ON_LEASE), (key, r.text)


@pytest.mark.parametrize(
    "key",
    sorted(k for k, v in EXPECTED.items() if v[0] is not None),
    ids=lambda k: f"{k[0]} {k[1]}",
)
def test_only_routes_with_a_budget_count_against_it(client, key):
    """Both budgets exhausted: a route that counts is 429 (with the lease held: past the lease
    check), naming its budget; one that does not goes on to its own answer."""
    method, path = key
    role, _, budget = EXPECTED[key]
    state = client.app.state
    lease = client.post("/api/lease", json={"name": "t", "force": True},
                        headers={"Authorization": f"Bearer {PILOT}"}).json()["lease"]  # fmt: skip
    saved = state.limiter, state.view_limiter
    state.limiter = RateLimiter(1e-9, 0.0)
    state.view_limiter = RateLimiter(1e-9, 0.0, "replay view actions")
    try:
        r = call(client, method, path, TOKEN[role], lease)
    finally:
        state.limiter, state.view_limiter = saved
    if budget is None:
        assert r.status_code != 429, (key, r.text)
    else:
        assert r.status_code == 429, (key, r.text)
        what = "commands" if budget is COMMANDS else "replay view actions"
        assert r.json()["message"].startswith(f"{what}:"), (key, r.text)


def test_the_websocket_needs_a_viewer_token(client):
    for path, role in WEBSOCKETS.items():
        with client.websocket_connect(path) as ws:
            assert ws.receive_json()["type"] == "error"
        with client.websocket_connect(f"{path}?token={TOKEN[role]}") as ws:
            assert ws.receive_json()["type"] == "hello"
