"""The API's OpenAPI document, as checked in at `docs/openapi.json` (the dashboard generates its
TypeScript types from that file; a test fails when it is not current)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

DOCUMENT = Path(__file__).resolve().parents[1] / "docs" / "openapi.json"


def document() -> dict[str, Any]:
    """The OpenAPI document of an app with default settings (no process is started)."""
    from backend.app import create_app
    from backend.settings import Settings

    return create_app(Settings(viewer_port=0)).openapi()


def text() -> str:
    """The document as written to disk: stable key order, two-space indent, final newline."""
    return json.dumps(document(), indent=2, ensure_ascii=False) + "\n"
