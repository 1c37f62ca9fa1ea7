#!/usr/bin/env bash
# Go-Zone set-up: SWI-Prolog >= 9.1.12, then .venv/ with the project installed in editable mode.
# Idempotent: a second run only checks what is there (a few seconds).
set -euo pipefail
cd "$(dirname "$0")/.."

log() { echo "setup: $*" >&2; }
as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }

# System packages the project uses beyond Python: graphviz renders the mission nets as SVG;
# chromium is the real browser the ground station's tests drive through Playwright (Playwright
# cannot download its own browsers at sea, nor on a machine without internet).
need=()
command -v dot >/dev/null 2>&1 || need+=(graphviz)
if [ ${#need[@]} -gt 0 ] && command -v apt-get >/dev/null 2>&1; then
  log "installing ${need[*]} with apt-get"
  as_root apt-get update -qq >&2 || true
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >&2
fi
# Best effort: without a browser the station's browser tests skip, saying so.
if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  log "installing chromium with apt-get (the ground station's browser tests)"
  { as_root apt-get update -qq >&2 || true
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >&2
  } || log "chromium could not be installed: tests/test_station_browser.py will skip"
fi

swibin=$(bash scripts/setup-swipl.sh)
export PATH="$swibin:$PATH"
log "SWI-Prolog: $(swipl --version), at $(command -v swipl)"

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  log "creating .venv with $($PY --version)"
  "$PY" -m venv .venv
fi

# Re-install when pyproject.toml changed or SWI-Prolog moved (janus-swi is built against it).
stamp=.venv/.gozone-installed
want="$(sha256sum pyproject.toml | cut -d' ' -f1) $swibin"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ] || ! .venv/bin/python -c 'import janus_swi, reasoning' 2>/dev/null; then
  log "installing the project and its dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip >&2
  # janus-swi compiles against the swipl found on PATH; --no-cache-dir so it never reuses a
  # wheel built against another SWI-Prolog.
  .venv/bin/python -m pip install -q --no-cache-dir --no-binary janus-swi janus-swi >&2
  .venv/bin/python -m pip install -q -e '.[test]' >&2
  echo "$want" > "$stamp"
fi
.venv/bin/python -c 'import janus_swi' || { log "janus-swi does not import"; exit 1; }
# numba's compiled exploration loop, every token width, ahead of the first `validate --pnml`
# (about half a minute the first time, a second when cached)
.venv/bin/python -m petri._bfs_jit >&2 || log "the compiled exploration loop did not build: the plain one is used"
bash scripts/setup-ros.sh   # ROS1 (Debian's packages) for the Folaga adapter, rosbags
log "ready: .venv/bin/gozone (SWI-Prolog: $(command -v swipl); put $swibin on PATH to run swipl yourself)"
