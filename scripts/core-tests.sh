#!/usr/bin/env bash
# The compute core's tests in a second environment (.venv-core) that has the
# studio without its gui extra: no Qt, VTK or pyvista. GA worker processes and
# cluster workers run the core alone, so it must work (and be tested) alone.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv-core/bin/python ]; then
    python3 -m venv .venv-core
fi
stamp=.venv-core/.installed-$(sha1sum pyproject.toml | cut -c1-12)
if [ ! -f "$stamp" ]; then
    .venv-core/bin/python -m pip install -q --upgrade pip
    .venv-core/bin/python -m pip install -q -e '.[core-test]'
    rm -f .venv-core/.installed-*
    touch "$stamp"
fi
export STUDIO_CORE_ENV=1
exec .venv-core/bin/python -m pytest --no-xvfb -q -p no:cacheprovider \
    tests/test_core_env.py tests/geometry tests/design tests/mechanics tests/assembly \
    tests/optimize tests/cli tests/export tests/test_results_best.py "$@"
