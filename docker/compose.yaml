# taskkb scaled out (docs/deploy.md): proxy + N API processes + M ingest workers, one shared store
# (Oxigraph server; Virtuoso with `--profile virtuoso`, see below) and one PostgreSQL job queue.
#   TASKKB_TOKEN=... docker compose -f docker/compose.yaml up --build --scale taskkb=2 --scale worker=2
# taskkb: http://localhost:8000 (nginx, round robin over the API processes)
# Oxigraph (SPARQL query /query, update /update, GSP /store): http://localhost:7878
services:
  proxy:
    image: nginx:1.27-alpine
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      - taskkb
    restart: unless-stopped

  taskkb:  # the API processes: accept uploads into the queue, answer from the store
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["taskkb", "serve", "--host", "0.0.0.0", "--port", "8000", "--data", "/data", "--no-ingest"]
    environment:
      # A profile: taskkb knows the Oxigraph server's endpoints and its union default graph
      # (ontology/backends/profiles.py). Virtuoso: virtuoso+http://dba:${VIRTUOSO_DBA_PASSWORD}@virtuoso:8890
      TASKKB_STORE: oxigraph+http://oxigraph:7878
      TASKKB_QUEUE: postgresql://taskkb:taskkb@postgres:5432/taskkb
      TASKKB_TOKEN: ${TASKKB_TOKEN:?set TASKKB_TOKEN, the write token every API process shares}
      TASKKB_DATA: /data
    volumes:
      - taskkb-data:/data   # trajectory arrays and kept recordings: written by the workers, read by the API processes
    deploy:
      replicas: 2
    depends_on:
      - oxigraph
      - postgres
    restart: unless-stopped

  worker:  # ingest workers: parse in parallel, write the store one at a time (the queue's lock)
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["taskkb", "worker", "--data", "/data", "--processes", "2"]
    environment:
      TASKKB_STORE: oxigraph+http://oxigraph:7878
      TASKKB_QUEUE: postgresql://taskkb:taskkb@postgres:5432/taskkb
      TASKKB_DATA: /data
    volumes:
      - taskkb-data:/data
    deploy:
      replicas: 2
    depends_on:
      - oxigraph
      - postgres
    restart: unless-stopped

  oxigraph:
    image: ghcr.io/oxigraph/oxigraph:0.5
    command: ["serve", "--location", "/data", "--bind", "0.0.0.0:7878"]
    volumes:
      - oxigraph-data:/data
    ports:
      - "127.0.0.1:7878:7878"
    restart: unless-stopped

  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: taskkb
      POSTGRES_PASSWORD: taskkb
      POSTGRES_DB: taskkb
    volumes:
      - postgres-data:/var/lib/postgresql/data
    restart: unless-stopped

  virtuoso:  # instead of oxigraph: `--profile virtuoso`, and TASKKB_STORE=virtuoso+http://... above
    image: openlink/virtuoso-opensource-7:7.2
    profiles: ["virtuoso"]
    environment:
      DBA_PASSWORD: ${VIRTUOSO_DBA_PASSWORD:-change-me}
    volumes:
      - virtuoso-data:/database
    restart: unless-stopped

volumes:
  oxigraph-data:
  postgres-data:
  virtuoso-data:
  taskkb-data:
