#!/usr/bin/env bash
# Set up scraperflow and run the whole test suite on a fresh machine.
#  - installs the LIGGGHTS DEM engine (Debian package, lean) when it is missing and we are root,
#    so the DEM tests run instead of skipping;
#  - creates .venv, installs the package with its test extras, runs pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v liggghts >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing LIGGGHTS (DEM engine) =="
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends liggghts >/dev/null
  else
    echo "== LIGGGHTS not found and cannot install it (needs root + apt-get): the DEM tests will be skipped =="
  fi
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
.venv/bin/python -m pip install -q -e ".[test]"
export MPLBACKEND=Agg
exec .venv/bin/python -m pytest -q "$@"
