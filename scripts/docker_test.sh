#!/usr/bin/env bash
# `make docker-test`: build the Dockerfile for real with podman and check the running container.
#
# 1. ../shared/tools/container-smoke.sh builds the image unchanged (stand-in python:3.11-slim, no
#    registry) and GETs /api/health and / from the host; it removes its container when it exits.
# 2. Then, with the same podman configuration (WORK_DIR), this script starts the built image again
#    and checks what the smoke script does not: a POST /api/simulate from the host with a physical
#    answer, the image's HEALTHCHECK, that the server runs as a non-root user, and that a container
#    with no network at all still answers the API from inside.
# Env: WORK_DIR (default /tmp/container-smoke), PORT (default 18631), SMOKE (path of the smoke script).
# Prints 'N passed, M failed' last; exits non-zero on any failure.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SMOKE=${SMOKE:-$ROOT/../shared/tools/container-smoke.sh}
export WORK_DIR=${WORK_DIR:-/tmp/container-smoke}
export PORT=${PORT:-18631}
export CHECK_PATHS=${CHECK_PATHS:-"/api/health /"}
IMAGE=localhost/app-under-test:smoke
NAME=walker-docker-test
[ -x "$SMOKE" ] || [ -f "$SMOKE" ] || { echo "no smoke script at $SMOKE"; echo "0 passed, 1 failed"; exit 1; }

start=$(date +%s)
bash "$SMOKE" "$ROOT"
echo "smoke script (build + GET checks): $(( $(date +%s) - start )) s"

export CONTAINERS_STORAGE_CONF="$WORK_DIR/storage.conf" CONTAINERS_CONF="$WORK_DIR/containers.conf"
size=$(podman image inspect -f '{{.Size}}' "$IMAGE")
echo "image size: $(( size / 1000000 )) MB"

passed=0 failed=0
ok() { echo "ok: $*"; passed=$((passed + 1)); }
bad() { echo "FAILED: $*"; failed=$((failed + 1)); }
cleanup() { podman rm -f "$NAME" "$NAME-offline" >/dev/null 2>&1 || true; }
trap cleanup EXIT
cleanup

# (podman prints "unable to get systemd connection" for HEALTHCHECK timers here: harmless, hidden.)
cid=$(podman run -d --name "$NAME" -p "127.0.0.1:$PORT:8000" "$IMAGE" 2>"$WORK_DIR/run.log")
up=
for _ in $(seq 1 120); do
  if curl -fsS -o /dev/null "http://127.0.0.1:$PORT/api/health" 2>/dev/null; then up=1; break; fi
  [ "$(podman inspect -f '{{.State.Running}}' "$cid")" = true ] || break
  sleep 0.5
done
if [ -z "$up" ]; then
  bad "container did not answer /api/health"; podman logs "$cid" 2>&1 | tail -30
else
  # POST /api/simulate from the host with the assignment's parameters; the answer must be a walk.
  body='{"touchdown_angle": 68, "stiffness": 10000, "energy": 810, "duration": 10}'
  if curl -fsS -o "$WORK_DIR/simulate.json" -H 'Content-Type: application/json' \
      -d "$body" "http://127.0.0.1:$PORT/api/simulate"; then
    if python3 - "$WORK_DIR/simulate.json" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
def find(d, key):
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            r = find(v, key)
            if r is not None:
                return r
    return None
status, speed = find(doc, "status"), find(doc, "mean_speed")
print(f"POST /api/simulate -> status={status}, mean_speed={speed}")
sys.exit(0 if status == "completed" and speed is not None and 1.0 < float(speed) < 1.2 else 1)
PY
    then ok "POST /api/simulate from the host"; else bad "POST /api/simulate answer"; fi
  else
    bad "POST /api/simulate from the host"; podman logs "$cid" 2>&1 | tail -20
  fi
  if podman healthcheck run "$cid" >/dev/null 2>&1; then ok "HEALTHCHECK passes"
  else bad "HEALTHCHECK (podman healthcheck run)"; fi
  uid=$(podman exec "$cid" id -u)
  if [ "$uid" != 0 ]; then ok "server runs as uid $uid"; else bad "server runs as root"; fi
fi

# No network at all: the container must still start and answer from inside.
podman run -d --name "$NAME-offline" --network none "$IMAGE" >/dev/null 2>>"$WORK_DIR/run.log"
up=
for _ in $(seq 1 120); do
  if podman exec "$NAME-offline" python -c "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/api/health', timeout=2)" >/dev/null 2>&1; then up=1; break; fi
  [ "$(podman inspect -f '{{.State.Running}}' "$NAME-offline")" = true ] || break
  sleep 0.5
done
if [ -n "$up" ]; then ok "answers /api/health with --network none"
else bad "no answer with --network none"; podman logs "$NAME-offline" 2>&1 | tail -20; fi

echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
