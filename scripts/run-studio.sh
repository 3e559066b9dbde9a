#!/usr/bin/env bash
# Set everything up, then open the studio with the hemisphere example loaded.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/studio "$@"
