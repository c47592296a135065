# taskkb service image. The build runs `make install`, exactly what a developer and CI run, so the
# image steps are exercised by CI even where no Docker engine is available.
# Build from the repository root:  docker build -f docker/Dockerfile -t taskkb .
FROM python:3.11-slim

# make for `make install`; Java 17 for HermiT (`python -m ontology.reasoning`, never per request).
RUN apt-get update \
 && apt-get install -y --no-install-recommends make openjdk-17-jre-headless \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml Makefile README.md ./
COPY app ./app
COPY ingest ./ingest
COPY ontology ./ontology
COPY queries ./queries
COPY schemas ./schemas
RUN make install PYTHON=python3

ENV TASKKB_DATA=/data \
    PATH=/app/.venv/bin:$PATH
VOLUME /data
EXPOSE 8000
# TASKKB_STORE (e.g. http://oxigraph:7878) switches to the remote store; unset = embedded under /data.
CMD ["taskkb", "serve", "--host", "0.0.0.0", "--port", "8000", "--data", "/data"]
