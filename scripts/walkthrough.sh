#!/usr/bin/env bash
# Regenerates the pictures of the README's walkthrough (docs/walkthrough/*.png)
# from the replay scripts next to them, with the app itself (headless).
#   scripts/walkthrough.sh [BUILD_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
bin="$build/morphtable"
[ -x "$bin" ] || { echo "walkthrough: no $bin (build first: ./scripts/run.sh or meson/ninja)" >&2; exit 1; }
# Pictures for people: 4x MSAA even on lavapipe (the app uses none there by default).
export MORPHTABLE_SAMPLES="${MORPHTABLE_SAMPLES:-4}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
dir="$root/docs/walkthrough"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# A partition cache of its own: the scripts start from the automatic parts, and
# the part edits one makes (2b-edit-parts) never reach the user's cache.
export XDG_CACHE_HOME="$tmp/cache"
for script in "$dir"/*.replay; do
  echo "walkthrough: $(basename "$script")" >&2
  # Recordings and exports a script makes stay in the temporary folder.
  "$bin" --headless --replay "$script" --capture "$tmp" >/dev/null
done
cp "$tmp"/*.png "$dir"/
echo "walkthrough: pictures in $dir" >&2
