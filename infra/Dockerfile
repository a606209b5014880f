# One Dockerfile, three targets:
#   campata  the platform image: every service (CAMPATA_SERVICES=scenes|parser|images|sparql|ntrip),
#            the `campata` CLI, the Oxigraph server (the `oxigraph` wheel pinned in backend/), so
#            the graph server is the version the test suite runs against, and the built browser
#            client, which the scenes service serves beside its API;
#   proxy    Caddy terminating TLS and routing each path to its service;
#   frontend the build stage of the browser client (not run on its own).
# Build context: the repository root (see docker-compose.yml); Dockerfile.dockerignore beside this
# file keeps the host's node_modules, builds and data out of it.

# ---- frontend: build the browser client (Vite) ----------------------------------------------------
# Node 20 LTS, as on the development machines; the type check runs in `make test`, not here.
FROM node:20-bookworm AS frontend
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY frontend/ ./
RUN npx vite build

# ---- campata: the platform services ---------------------------------------------------------------
FROM python:3.11-slim AS campata
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
# libgomp1: OpenMP runtime of ifcopenshell's geometry kernels; proj-data: the EGM96 geoid grid
# (/usr/share/proj/egm96_15.gtx) that turns ellipsoidal photo altitudes into heights above sea level.
RUN apt-get update \
 && apt-get install -y --no-install-recommends libgomp1 proj-data \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/campata
COPY backend/ ./backend/
COPY infra/minio/ ./infra/minio/
RUN pip install ./backend \
 && useradd --system --uid 10001 --home-dir /var/lib/campata --create-home campata \
 && mkdir -p /data \
 && chown campata:campata /data
COPY --from=frontend /src/frontend/dist ./client/
USER campata
ENV CAMPATA_DATA_DIR=/var/lib/campata \
    CAMPATA_HOST=0.0.0.0 \
    CAMPATA_PORT=8000 \
    CAMPATA_CLIENT_DIR=/opt/campata/client
EXPOSE 8000
CMD ["campata", "serve"]

# ---- proxy: TLS termination and routing -----------------------------------------------------------
FROM caddy:2.10-alpine AS proxy
COPY infra/caddy/Caddyfile /etc/caddy/Caddyfile
