#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the closed-loop demo in real time: the air unit flies a
# simulated PX4 while a simulated pad broadcasts the people around it as signed MAVLink over UDP.
# Any extra arguments go to `panodock sim` (e.g. --scenario two_people_alpha --alpha 2).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
exec .venv/bin/panodock sim --scenario person_stays --plot out/demo.png "$@"
