"""What the routes depend on, as FastAPI dependencies: the app's engine and settings."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request, WebSocket

from backend.engine import Engine
from backend.settings import Settings


def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def get_ws_engine(websocket: WebSocket) -> Engine:
    return websocket.app.state.engine


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


EngineDep = Annotated[Engine, Depends(get_engine)]
WsEngineDep = Annotated[Engine, Depends(get_ws_engine)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
