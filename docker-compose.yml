# Campata, production-like: MinIO (data lake), an Oxigraph server (knowledge graph), one container
# per platform service (all from the one image built by infra/Dockerfile) and Caddy terminating TLS.
#
#   cp infra/env.example .env     # then fill in every secret (see infra/README.md)
#   docker compose up -d --build
#   docker compose run --rm scenes campata users add admin --role admin
#   docker compose run --rm scenes campata tokens create admin
#
# Only the proxy publishes ports. Secrets come from the environment (.env beside this file);
# Compose refuses to start while one is missing, and the platform refuses default secrets in
# production mode (campata.config.check_secrets).
name: campata

x-campata: &campata
  image: campata:0.1.0
  build:
    context: .
    dockerfile: infra/Dockerfile
    target: campata
  restart: unless-stopped
  environment: &campata-env
    CAMPATA_MODE: production
    CAMPATA_SECRET_KEY: ${CAMPATA_SECRET_KEY:?set CAMPATA_SECRET_KEY in .env (openssl rand -hex 32)}
    CAMPATA_DATA_DIR: /var/lib/campata
    CAMPATA_HOST: 0.0.0.0
    CAMPATA_PORT: "8000"
    # uvicorn trusts X-Forwarded-Proto/For from the proxy, the only client on the internal network,
    # so absolute URLs the services write (e.g. the SPARQL service description) say https://.
    FORWARDED_ALLOW_IPS: "*"
    CAMPATA_GRAPH: sparql
    CAMPATA_GRAPH_QUERY_URL: http://oxigraph:7878/query
    CAMPATA_GRAPH_UPDATE_URL: http://oxigraph:7878/update
    CAMPATA_GRAPH_STORE_URL: http://oxigraph:7878/store
    CAMPATA_LAKE: s3
    CAMPATA_S3_ENDPOINT: minio:9000
    CAMPATA_S3_SECURE: "false"
    CAMPATA_S3_BUCKET: campata
    CAMPATA_S3_ACCESS_KEY: campata-app
    CAMPATA_S3_SECRET_KEY: ${CAMPATA_S3_SECRET_KEY:?set CAMPATA_S3_SECRET_KEY in .env (openssl rand -hex 32)}
  volumes:
    # The platform index (users and tokens, jobs, spatial index): one SQLite file in WAL mode shared
    # by the services of this host.
    - campata-index:/var/lib/campata
  command: ["campata", "serve"]
  healthcheck:
    test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]
    interval: 15s
    timeout: 5s
    retries: 5
    start_period: 20s
  depends_on:
    oxigraph:
      condition: service_healthy
    minio-init:
      condition: service_completed_successfully

services:
  minio:
    image: minio/minio:RELEASE.2025-04-22T22-12-26Z
    command: ["server", "/data", "--address", ":9000", "--console-address", ":9001"]
    restart: unless-stopped
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:?set MINIO_ROOT_USER in .env}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD in .env (openssl rand -hex 32)}
    volumes:
      - minio-data:/data
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 10s

  minio-init:
    # Creates the lake bucket and the platform's own MinIO user, limited to that bucket.
    image: campata:0.1.0
    build:
      context: .
      dockerfile: infra/Dockerfile
      target: campata
    command: ["python", "/opt/campata/infra/minio/init.py"]
    environment:
      MINIO_ENDPOINT: minio:9000
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:?set MINIO_ROOT_USER in .env}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD in .env}
      CAMPATA_S3_BUCKET: campata
      CAMPATA_S3_ACCESS_KEY: campata-app
      CAMPATA_S3_SECRET_KEY: ${CAMPATA_S3_SECRET_KEY:?set CAMPATA_S3_SECRET_KEY in .env}
    restart: "no"
    depends_on:
      minio:
        condition: service_healthy

  oxigraph:
    # The Oxigraph server shipped in the platform image (the `oxigraph` wheel pinned in backend/).
    image: campata:0.1.0
    build:
      context: .
      dockerfile: infra/Dockerfile
      target: campata
    command: ["oxigraph", "serve", "--location", "/data", "--bind", "0.0.0.0:7878", "--union-default-graph"]
    restart: unless-stopped
    volumes:
      - oxigraph-data:/data
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:7878/query?query=ASK%7B%7D', timeout=4)"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 5s

  scenes:
    <<: *campata
    environment:
      <<: *campata-env
      CAMPATA_SERVICES: scenes

  parser:
    # Runs the background jobs (IFC parsing) as well as the jobs API.
    <<: *campata
    environment:
      <<: *campata-env
      CAMPATA_SERVICES: parser

  images:
    <<: *campata
    environment:
      <<: *campata-env
      CAMPATA_SERVICES: images

  sparql:
    <<: *campata
    environment:
      <<: *campata-env
      CAMPATA_SERVICES: sparql

  ntrip:
    <<: *campata
    environment:
      <<: *campata-env
      CAMPATA_SERVICES: ntrip

  proxy:
    build:
      context: .
      dockerfile: infra/Dockerfile
      target: proxy
    image: campata-proxy:0.1.0
    restart: unless-stopped
    environment:
      CAMPATA_DOMAIN: ${CAMPATA_DOMAIN:-localhost}
      CAMPATA_TLS: ${CAMPATA_TLS:-internal}
    ports:
      - "80:80"
      - "443:443"
      - "443:443/udp"
    volumes:
      - caddy-data:/data
      - caddy-config:/config
    depends_on:
      scenes:
        condition: service_healthy
      parser:
        condition: service_healthy
      images:
        condition: service_healthy
      sparql:
        condition: service_healthy
      ntrip:
        condition: service_healthy

volumes:
  minio-data:
  oxigraph-data:
  campata-index:
  caddy-data:
  caddy-config:
