#!/usr/bin/env bash
# The main job: creates .venv if missing, then runs the start scenario demo.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/ensure_venv.sh"
cd "$root"
exec "$root/.venv/bin/dct-mount-sim" demo "$@"
