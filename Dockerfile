# uvms-console: the simulator and (later) the backend, in one image.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MPLBACKEND=Agg

WORKDIR /app
COPY pyproject.toml README.md ./
COPY sim ./sim
COPY backend ./backend
RUN pip install --no-cache-dir .

EXPOSE 8000 8080
CMD ["uvms", "paper", "--out", "/data/paper"]
