# taskkb with an Oxigraph server as its remote SPARQL store.
#   docker compose -f docker/compose.yaml up --build
# taskkb: http://localhost:8000 ; Oxigraph (SPARQL query /query, update /update, GSP /store): http://localhost:7878
services:
  oxigraph:
    image: ghcr.io/oxigraph/oxigraph:0.5
    command: ["serve", "--location", "/data", "--bind", "0.0.0.0:7878"]
    volumes:
      - oxigraph-data:/data
    ports:
      - "127.0.0.1:7878:7878"
    restart: unless-stopped

  taskkb:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      # A base URL: taskkb derives /query, /update and /store from it (ontology/backends/remote.py).
      TASKKB_STORE: http://oxigraph:7878
      TASKKB_DATA: /data
    volumes:
      - taskkb-data:/data   # jobs and the trajectory array store stay local to the service
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      - oxigraph
    restart: unless-stopped

volumes:
  oxigraph-data:
  taskkb-data:
