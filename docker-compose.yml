services:
  uvms:
    build:
      context: .
      dockerfile: Dockerfile
    image: uvms-console:latest
    ports:
      - "127.0.0.1:8000:8000"   # dashboard and REST/websocket API
      - "127.0.0.1:8080:8080"   # viser 3D view
    volumes:
      - ./out:/data
    environment:
      MPLBACKEND: Agg
    restart: unless-stopped
