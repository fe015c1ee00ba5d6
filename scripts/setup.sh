#!/usr/bin/env bash
# Create .venv and install PanoDock with everything pinned (constraints.txt), saying what it does at
# each step. Re-runs are quick: nothing is reinstalled while pyproject.toml and constraints.txt are
# unchanged. Needs Python 3.11: the pinned CPU build of torch (2.13.0) exists for 3.11 only, and any
# other Python makes pip fetch a ~530 MB CUDA build instead.
set -euo pipefail
cd "$(dirname "$0")/.."
step() { printf '[setup] %s\n' "$*"; }
PY="${PYTHON:-}"
if [ -z "$PY" ]; then
  for candidate in python3.11 python3; do
    if command -v "$candidate" >/dev/null 2>&1; then PY="$candidate"; break; fi
  done
fi
if [ -z "$PY" ]; then
  echo "[setup] error: no python3.11 found; install Python 3.11 (e.g. apt install python3.11-venv) or set PYTHON=/path/to/python3.11" >&2
  exit 2
fi
version=$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
if [ "$version" != "3.11" ]; then
  echo "[setup] error: $PY is Python $version; PanoDock's pinned CPU torch needs Python 3.11 (another Python pulls a 530 MB CUDA torch). Install python3.11 and run: PYTHON=python3.11 scripts/setup.sh (or the air unit only: pip install -c constraints.txt -e .)" >&2
  exit 2
fi
# System packages some tests need: Debian's chromium and chromium-driver (the operator page's browser
# test drives the system browser through Selenium; nothing downloads a browser) and mosquitto (the
# MQTT tests' broker). Installed only when missing, so a re-run costs nothing.
missing=()
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
[ -x /usr/bin/chromedriver ] || missing+=(chromium-driver)
command -v mosquitto >/dev/null 2>&1 || [ -x /usr/sbin/mosquitto ] || missing+=(mosquitto)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    step "installing Debian packages: ${missing[*]}"
    if ! { apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null; }; then
      step "warning: apt-get could not install ${missing[*]}: the tests that need them skip"
    fi
  else
    step "warning: ${missing[*]} missing and not root (or no apt-get): the tests that need them skip"
  fi
fi
if [ -x .venv/bin/python ]; then
  step "using .venv ($(.venv/bin/python --version))"
else
  step "creating .venv with $PY (Python $version)"
  "$PY" -m venv .venv
fi
stamp=".venv/.panodock-$(cat pyproject.toml constraints.txt | sha256sum | cut -c1-16)"
if [ ! -f "$stamp" ]; then
  step "installing PanoDock and its pinned packages (.[all]: air, ground with torch/OpenCV/ONNX, sim, test); pip prints each package"
  .venv/bin/python -m pip install --disable-pip-version-check --progress-bar off -c constraints.txt -e ".[all]" \
    | grep --line-buffered -E '^(Collecting|Installing|Successfully|ERROR)' || true
  .venv/bin/python -c 'import panodock, air, ground' || { echo "[setup] error: the install failed (see pip's lines above)" >&2; exit 1; }
  # The air unit runs with PYTHONOPTIMIZE=2 as deployed: byte-compile what it imports at that level.
  step "byte-compiling numpy, scipy and pymavlink for the air unit (PYTHONOPTIMIZE=2)"
  site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  .venv/bin/python -m compileall -q -o 2 "$site/numpy" "$site/scipy" "$site/pymavlink" >/dev/null || true
  rm -f .venv/.panodock-*
  touch "$stamp"
else
  step "packages already installed (pyproject.toml and constraints.txt unchanged)"
fi
# Byte-compile once, so that units start fast even where PYTHONDONTWRITEBYTECODE is set
# (the generated dialect module is large: compiling it at every start costs ~0.5 s and ~70 MB).
step "byte-compiling panodock, air, ground"
.venv/bin/python -m compileall -q -o 0 -o 2 panodock air ground mavlink_dialect >/dev/null
step "done: .venv/bin/panodock --version -> $(.venv/bin/panodock --version 2>/dev/null || echo '?')"
