#!/usr/bin/env bash
# Set everything up, then run the whole test suite headless: lint, the
# import contracts and pytest (GUI tests under Xvfb through pytest-xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export QT_QPA_PLATFORM=xcb   # QtInteractor cannot render with "offscreen"
.venv/bin/ruff check studio tests
.venv/bin/lint-imports
# The desktop bundle (packaging/): built once here, where its time shows,
# whenever the run includes tests/packaging (the whole suite does), then
# launched by tests/packaging/test_bundle.py. A failed build is reported by
# that test (STUDIO_BUNDLE holds no executable), so the rest still runs.
wants_bundle=0
paths=0
for arg in "$@"; do
    case "$arg" in
        -*) ;;
        *"not slow"*) wants_bundle=-1 ;;
        *) paths=$((paths + 1))
           case "$arg" in tests|tests/|tests/packaging*|*test_bundle*) wants_bundle=1 ;; esac ;;
    esac
done
[ "$paths" -eq 0 ] && [ "$wants_bundle" -eq 0 ] && wants_bundle=1
if [ "$wants_bundle" = 1 ] && [ -z "${STUDIO_BUNDLE:-}" ]; then
    bundle_start=$(date +%s)
    if ! BUNDLE_DIST="$PWD/build/bundle-dist" BUNDLE_WORK="$PWD/build/bundle-work" \
            bash packaging/build-linux.sh; then
        echo "run-tests: the desktop bundle's build failed (above)" >&2
    fi
    echo "run-tests: desktop bundle step took $(( $(date +%s) - bundle_start )) s" >&2
    export STUDIO_BUNDLE="$PWD/build/bundle-dist/buckle-studio"
fi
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
# what GA and cluster workers run on must not need the GUI stack. Only for the
# whole suite (no paths given): a run of some tests runs just those.
if [ "$paths" -eq 0 ]; then
    bash scripts/core-tests.sh
fi
