#!/usr/bin/env bash
# Build the one-folder Linux bundle of Buckle Studio from packaging/studio.spec:
#   bash packaging/build-linux.sh              -> dist/buckle-studio/
#   BUNDLE_DIST=/tmp/out bash packaging/build-linux.sh
# It installs what the build needs (the venv with the [bundle] extra through
# scripts/setup.sh; binutils, whose objdump PyInstaller reads the libraries'
# dependencies with), builds, adds the desktop entry and the icon, and prints
# the bundle's size and the build's time. Windows and macOS: packaging/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
DIST=${BUNDLE_DIST:-$ROOT/dist}
WORK=${BUNDLE_WORK:-$ROOT/build/pyinstaller}
NAME=buckle-studio
start=$(date +%s)

if ! command -v objdump >/dev/null 2>&1; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    echo "build-linux: installing Debian packages: binutils" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends binutils >/dev/null
fi
if [ ! -x .venv/bin/pyinstaller ]; then
    bash scripts/setup.sh   # installs '.[all]', which holds the [bundle] extra
fi
if [ ! -x .venv/bin/pyinstaller ]; then
    echo "build-linux: .venv/bin/pyinstaller is missing after scripts/setup.sh" \
         "(pyproject.toml's [bundle] extra)" >&2
    exit 1
fi

.venv/bin/pyinstaller packaging/studio.spec --noconfirm --log-level WARN \
    --distpath "$DIST" --workpath "$WORK"

APP=$DIST/$NAME
# VTK's and llvmlite's libraries come with their symbol tables (a third of
# their size); the dynamic symbols they are loaded by stay
find "$APP/_internal/vtkmodules" "$APP/_internal/llvmlite" -name '*.so*' -type f \
    -exec strip --strip-unneeded {} +
install -m 644 resources/icons/studio.svg "$APP/$NAME.svg"
install -m 644 packaging/$NAME.desktop "$APP/$NAME.desktop"
install -m 755 packaging/install-desktop-entry.sh "$APP/install-desktop-entry.sh"

size=$(du -sm "$APP" | cut -f1)
echo "build-linux: $APP: ${size} MB, built in $(( $(date +%s) - start )) s"
