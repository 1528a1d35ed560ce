services:
  uvms:
    build:
      context: .
      dockerfile: Dockerfile
    image: uvms-console:latest
    ports:
      - "127.0.0.1:8000:8000"   # dashboard, REST API and telemetry websocket
      - "127.0.0.1:8080:8080"   # viser 3D view
      - "127.0.0.1:8081-8084:8081-8084"   # replay 3D views (one per replaying page)
    environment:
      UVMS_SCENARIO: pool-depth
      UVMS_TELEMETRY_HZ: "50"
      UVMS_REPLAY_VIEW_PORTS: "8081-8084"
    volumes:
      - ./out:/app/out           # `docker compose run uvms uvms compare sea --out out/sea`
    restart: unless-stopped

  # A Dask cluster for `uvms campaign --scheduler tcp://dask-scheduler:8786` (same image: the
  # workers import the project). Start it with `docker compose up -d dask-scheduler dask-worker`
  # (`--scale dask-worker=N` for more machines' worth), then run the campaign as a client:
  #   docker compose run --rm uvms uvms campaign pool --out out/pool --scheduler tcp://dask-scheduler:8786
  # The client writes the results (./out); the workers only compute.
  dask-scheduler:
    image: uvms-console:latest
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "127.0.0.1:8786:8786"   # scheduler (clients outside compose: tcp://127.0.0.1:8786)
      - "127.0.0.1:8787:8787"   # Dask's diagnostics (with bokeh installed)
    restart: unless-stopped

  dask-worker:
    image: uvms-console:latest
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nworkers", "-1", "--nthreads", "1"]
    depends_on:
      - dask-scheduler
    restart: unless-stopped
