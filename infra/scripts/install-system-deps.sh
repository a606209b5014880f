#!/usr/bin/env bash
# Debian packages the test suites need: Chromium for Playwright, exiftool as an independent reader,
# Java and Maven for Apache Jena's SPARQL client; and the platform's EGM96 geoid grid (proj-data).
set -euo pipefail
need=()
[ -x /usr/bin/chromium ] || need+=(chromium chromium-driver)
command -v exiftool >/dev/null || need+=(libimage-exiftool-perl)
command -v g++ >/dev/null || need+=(g++)  # host build of the RTK firmware core (frontend/src/rtk/firmware.test.ts)
command -v caddy >/dev/null || need+=(caddy)  # parses and validates infra/caddy/Caddyfile in tests
command -v java >/dev/null || need+=(openjdk-17-jre-headless)  # Apache Jena: rsparql (tests/backend/sparql/test_jena.py), Fuseki (tests/backend/fuseki.py)
command -v mvn >/dev/null || need+=(maven)  # resolves Jena from Maven Central (tests/backend/sparql/jena/pom.xml, tests/backend/fuseki-server/pom.xml)
[ -f /usr/share/proj/egm96_15.gtx ] || need+=(proj-data)  # the EGM96 geoid grid (backend/campata/geo/geoid.py)
[ ${#need[@]} -eq 0 ] && exit 0
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
echo "install-system-deps: apt-get install ${need[*]}" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
