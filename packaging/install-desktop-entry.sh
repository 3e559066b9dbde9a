#!/usr/bin/env bash
# Put Buckle Studio in the desktop's application menu, for this user: the
# bundle's .desktop entry (with this folder's executable as an absolute path,
# since the bundle is not on PATH) and its icon under $XDG_DATA_HOME.
# Run it from the unpacked bundle: ./install-desktop-entry.sh
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
NAME=buckle-studio
DATA=${XDG_DATA_HOME:-$HOME/.local/share}
if [ ! -x "$HERE/$NAME" ]; then
    echo "install-desktop-entry: $HERE/$NAME is not there: run this script from the bundle's folder" >&2
    exit 1
fi
mkdir -p "$DATA/applications" "$DATA/icons/hicolor/scalable/apps"
install -m 644 "$HERE/$NAME.svg" "$DATA/icons/hicolor/scalable/apps/$NAME.svg"
# Exec/TryExec with the absolute path; a path with spaces is quoted as the spec asks
exe="\"$HERE/$NAME\""
sed -e "s|^Exec=$NAME |Exec=$exe |" -e "s|^TryExec=$NAME\$|TryExec=$HERE/$NAME|" \
    "$HERE/$NAME.desktop" > "$DATA/applications/$NAME.desktop"
chmod 644 "$DATA/applications/$NAME.desktop"
command -v update-desktop-database >/dev/null 2>&1 && update-desktop-database -q "$DATA/applications" || true
echo "install-desktop-entry: $DATA/applications/$NAME.desktop -> $HERE/$NAME"
