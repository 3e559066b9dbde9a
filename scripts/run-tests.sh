#!/usr/bin/env bash
# Set everything up, then run the whole test suite headless: lint, the
# import contracts and pytest (GUI tests under Xvfb through pytest-xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export QT_QPA_PLATFORM=xcb   # QtInteractor cannot render with "offscreen"
.venv/bin/ruff check studio tests
.venv/bin/lint-imports
exec .venv/bin/python -m pytest "$@"
