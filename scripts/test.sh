#!/usr/bin/env bash
# Set up scraperflow and run the whole test suite on a fresh machine.
#  - installs the LIGGGHTS DEM engine (Debian package, lean) when it is missing and we are root,
#    so the DEM tests run instead of skipping; likewise Chromium for the report's browser test;
#  - creates .venv, installs the package with its test extras, runs pytest.
# Dependency versions, three modes (the first argument, or an environment variable):
#  - default: the tested versions of constraints/locked.txt (pip install -c), what CI runs;
#  - --latest (or SCRAPERFLOW_LATEST=1): the newest versions pip picks, in a separate venv,
#    .venv-latest, to see whether a new release changes anything;
#  - --min-deps (or SCRAPERFLOW_MIN_DEPS=1): every direct dependency at its floor
#    (constraints/minimum.txt), in a separate venv, .venv-min.
# Any further arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

MIN_DEPS=${SCRAPERFLOW_MIN_DEPS:-0}
LATEST=${SCRAPERFLOW_LATEST:-0}
case "${1:-}" in
  --min-deps) MIN_DEPS=1; shift ;;
  --latest) LATEST=1; shift ;;
esac
if [ "$MIN_DEPS" = "1" ] && [ "$LATEST" = "1" ]; then
  echo "error: choose one of --min-deps (SCRAPERFLOW_MIN_DEPS=1) and --latest (SCRAPERFLOW_LATEST=1)" >&2
  exit 2
fi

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

# headless Chromium for the report's browser test (tests/report/test_report_browser.py)
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing Chromium (headless browser test of the HTML report) =="
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium >/dev/null  # with its recommends (fonts), as tested
  else
    echo "== Chromium not found and cannot install it (needs root + apt-get): the browser test will be skipped =="
  fi
fi

PY=${PYTHON:-python3}
VENV=.venv
CONSTRAINTS=()
if [ "$MIN_DEPS" = "1" ]; then
  VENV=.venv-min
  CONSTRAINTS=(-c constraints/minimum.txt)
  echo "== minimum dependency versions (constraints/minimum.txt) in $VENV =="
elif [ "$LATEST" = "1" ]; then
  VENV=.venv-latest
  echo "== newest dependency versions in $VENV =="
elif [ -f constraints/locked.txt ]; then
  CONSTRAINTS=(-c constraints/locked.txt)
fi
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
if [ "$LATEST" = "1" ]; then
  "$VENV/bin/python" -m pip install -q --upgrade --upgrade-strategy eager -e ".[test]"
else
  "$VENV/bin/python" -m pip install -q ${CONSTRAINTS[@]+"${CONSTRAINTS[@]}"} -e ".[test]"
fi
export MPLBACKEND=Agg
exec "$VENV/bin/python" -m pytest -q "$@"
