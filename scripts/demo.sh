#!/usr/bin/env bash
# Sets up everything (scripts/setup.sh) and runs the main job: `loadshare demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/loadshare demo "$@"
