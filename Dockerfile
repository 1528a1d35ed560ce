# uvms-console: the simulator, the real-time backend, the 3D view and the dashboard, one image.

# 1. the dashboard (TypeScript + Vite) -> frontend/dist
FROM node:20-slim AS dashboard
WORKDIR /app/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
RUN npm run build

# 2. the Python side; installed editable so the backend finds frontend/dist beside it
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MPLBACKEND=Agg \
    UVMS_HOST=0.0.0.0 \
    UVMS_VIEWER_HOST=0.0.0.0
WORKDIR /app
COPY pyproject.toml README.md ./
COPY sim ./sim
COPY backend ./backend
COPY cli ./cli
COPY docs ./docs
RUN pip install --no-cache-dir -e .
COPY --from=dashboard /app/frontend/dist ./frontend/dist

EXPOSE 8000 8080
CMD ["uvms", "serve"]
