"""GET /api/viewer/scene: the 3D view's scene state (diagnostics), a 404 in the one error body
when the server runs without the view, and left out of the OpenAPI document."""

from tests.test_api_errors import is_error_body


def test_viewer_scene_is_a_404_without_the_view_and_not_in_the_openapi_document(paused_client):
    is_error_body(paused_client.get("/api/viewer/scene"), 404, "not_found")
    is_error_body(paused_client.post("/api/viewer/scene"), 405, "method_not_allowed")
    assert "/api/viewer/scene" not in paused_client.get("/api/openapi.json").json()["paths"]
