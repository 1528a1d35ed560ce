"""No token in the logs (issue 17.11): uvicorn's access and websocket lines carry the path with
its query, `/ws/telemetry?token=...`; `uvms serve` prints only the tokens it generated."""

from __future__ import annotations

import logging

from backend import redact
from backend.auth import Tokens
from backend.server import token_lines

SECRET = "s3cret-Token_value"


def test_access_and_websocket_lines_show_no_token(caplog):
    redact.install()
    caplog.set_level(logging.INFO)
    # a uvicorn started earlier in this process set its loggers' levels and made them not
    # propagate: hear them directly, at INFO
    loggers = [logging.getLogger(name) for name in redact.ACCESS_LOGGERS]
    for logger in loggers:
        caplog.set_level(logging.INFO, logger=logger.name)
        logger.addHandler(caplog.handler)
    try:  # the very calls uvicorn makes (h11 access log; websockets' "accepted" line)
        logging.getLogger("uvicorn.access").info(
            '%s - "%s %s HTTP/%s" %d', "127.0.0.1:5000", "GET", f"/?token={SECRET}&x=1", "1.1", 200
        )
        logging.getLogger("uvicorn.error").info(
            '%s - "WebSocket %s" [accepted]', "127.0.0.1:5001",
            f"/ws/telemetry?rate=10&token={SECRET}",
        )  # fmt: skip
    finally:
        for logger in loggers:
            logger.removeHandler(caplog.handler)
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert SECRET not in text
    assert "/?token=***&x=1" in text and "/ws/telemetry?rate=10&token=***" in text


def test_only_generated_tokens_are_printed():
    given = Tokens({"viewer": "viewer-from-env-1", "pilot": "pilot-from-env-1", "admin": None})
    text = "\n".join(token_lines("http://127.0.0.1:8000/", given))
    assert "viewer-from-env-1" not in text and "pilot-from-env-1" not in text
    assert given.by_role["admin"] in text  # generated: shown once, nowhere else to find it
    assert "UVMS_PILOT_TOKEN" in text and "UVMS_VIEWER_TOKEN" in text
    fresh = Tokens({})
    text = "\n".join(token_lines("http://127.0.0.1:8000/", fresh))
    assert all(fresh.by_role[r] in text for r in ("viewer", "pilot", "admin"))
