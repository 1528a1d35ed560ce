"""docs/openapi.json is the server's current OpenAPI document (the dashboard's TypeScript types
are generated from it), and `uvms openapi --check` says so."""

from __future__ import annotations

from backend.openapi import DOCUMENT, text
from cli.main import main


def test_docs_openapi_json_is_current():
    assert DOCUMENT.read_text(encoding="utf-8") == text(), "run `uvms openapi` and commit"


def test_uvms_openapi_writes_and_checks(tmp_path, capsys):
    out = tmp_path / "openapi.json"
    assert main(["openapi", "--check", "--out", str(out)]) == 1
    assert main(["openapi", "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == text()
    assert main(["openapi", "--check", "--out", str(out)]) == 0
    out.write_text("{}\n", encoding="utf-8")
    assert main(["openapi", "--check", "--out", str(out)]) == 1
    assert "not current" in capsys.readouterr().err


def test_the_document_is_built_before_the_server_answers():
    """FastAPI builds it at the first request, on the event loop: seconds on a loaded host,
    while /healthz waited (issue 17's hostile rerun). The server builds it at startup."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.settings import Settings

    app = create_app(Settings(viewer_port=0))
    assert app.openapi_schema is None
    with TestClient(app):
        assert app.openapi_schema is not None
