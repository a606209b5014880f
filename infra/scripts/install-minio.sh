#!/usr/bin/env bash
# Build the pinned MinIO server from the Go module proxy (about 6 minutes once; cached after that).
# Usage: install-minio.sh [TARGET_BINARY]   default: ~/.cache/campata/minio-bin/minio
set -euo pipefail
MINIO_VERSION="v0.0.0-20260212201848-7aac2a2c5b7c"
target="${1:-$HOME/.cache/campata/minio-bin/minio}"
stamp="$target.version"
if [ -x "$target" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$MINIO_VERSION" ]; then
  exit 0
fi
command -v go >/dev/null || { echo "install-minio: Go toolchain not found (needed to build MinIO)" >&2; exit 1; }
mkdir -p "$(dirname "$target")"
echo "install-minio: building github.com/minio/minio@$MINIO_VERSION (first time only, ~6 min)" >&2
GOBIN="$(dirname "$target")" GOFLAGS=-mod=mod go install "github.com/minio/minio@$MINIO_VERSION"
[ "$(dirname "$target")/minio" = "$target" ] || mv "$(dirname "$target")/minio" "$target"
echo "$MINIO_VERSION" > "$stamp"
