"""uvms-console real-time backend (FastAPI + viser); filled by the backend issue."""
