#!/usr/bin/env bash
# Set everything up, then run the whole test suite headless: lint, the
# import contracts and pytest (GUI tests under Xvfb through pytest-xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export QT_QPA_PLATFORM=xcb   # QtInteractor cannot render with "offscreen"
.venv/bin/ruff check studio tests
.venv/bin/lint-imports
# A pytest that dies of a signal (segfault 139, abort 134) is run once more,
# whole, and says so: an intermittent crash inside PySide's deletion of a
# closed window (Shiboken unregisterWrapper, in a test's teardown; about one
# full run in four here, docs/gui.md "Known problems") is not a test result.
# Test failures (status 1) and a second crash fail the run as they are.
status=0
.venv/bin/python -m pytest "$@" || status=$?
if [ "$status" -ge 128 ]; then
    echo "run-tests: pytest died of signal $((status - 128)) (the known teardown crash," \
         "docs/gui.md 'Known problems'); running the whole suite once more" >&2
    status=0
    .venv/bin/python -m pytest "$@" || status=$?
fi
[ "$status" -eq 0 ] || exit "$status"
# The core's tests once more, in an environment without Qt/VTK (.venv-core):
# what GA and cluster workers run on must not need the GUI stack.
bash scripts/core-tests.sh
