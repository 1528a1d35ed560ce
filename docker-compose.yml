services:
  uvms:
    build:
      context: .
      dockerfile: Dockerfile
    image: uvms-console:latest
    ports:
      - "127.0.0.1:8000:8000"   # dashboard, REST API and telemetry websocket
      - "127.0.0.1:8080:8080"   # viser 3D view
    environment:
      UVMS_SCENARIO: pool-depth
      UVMS_TELEMETRY_HZ: "50"
    volumes:
      - ./out:/app/out           # `docker compose run uvms uvms compare sea --out out/sea`
    restart: unless-stopped
