"""Secrets out of the logs: uvicorn's access log prints every request's path with its query,
and the websocket takes its token as `?token=...` (browsers cannot set headers on one)."""

from __future__ import annotations

import logging
import re

_TOKEN = re.compile(r"((?:^|[?&])token=)[^&\s\"]*", re.IGNORECASE)
ACCESS_LOGGERS = ("uvicorn.access", "uvicorn.error")  # the websocket's lines go to the latter


def redact(text: str) -> str:
    """`text` with the value of every `token=` query parameter replaced by `***`."""
    return _TOKEN.sub(r"\1***", text)


class RedactTokens(logging.Filter):
    """Rewrites a record's message arguments (uvicorn logs the path as one) and message."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        return True


def install(names: tuple[str, ...] = ACCESS_LOGGERS) -> None:
    """Put the filter on these loggers (uvicorn's: after uvicorn configured its logging)."""
    for name in names:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactTokens) for f in logger.filters):
            logger.addFilter(RedactTokens())
