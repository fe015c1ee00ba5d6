#!/usr/bin/env bash
# Create .venv and install PanoDock with everything pinned (constraints.txt). Re-runs are quick:
# nothing is reinstalled while pyproject.toml and constraints.txt are unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-}"
if [ -z "$PY" ]; then
  for candidate in python3.11 python3.10 python3; do
    if command -v "$candidate" >/dev/null 2>&1; then PY="$candidate"; break; fi
  done
fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
stamp=".venv/.panodock-$(cat pyproject.toml constraints.txt | sha256sum | cut -c1-16)"
if [ ! -f "$stamp" ]; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e ".[all]"
  # The air unit runs with PYTHONOPTIMIZE=2 as deployed: byte-compile what it imports at that level.
  site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  .venv/bin/python -m compileall -q -o 2 "$site/numpy" "$site/scipy" "$site/pymavlink" >/dev/null || true
  rm -f .venv/.panodock-*
  touch "$stamp"
fi
# Byte-compile once, so that units start fast even where PYTHONDONTWRITEBYTECODE is set
# (the generated dialect module is large: compiling it at every start costs ~0.5 s and ~70 MB).
.venv/bin/python -m compileall -q -o 0 -o 2 panodock air ground mavlink_dialect >/dev/null
