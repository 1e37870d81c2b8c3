#!/usr/bin/env bash
# Sets up, builds and runs morphtable (the main job) on the embedded default model, or on the
# arguments given: ./scripts/run.sh [MODEL] [--headless] [--capture DIR] ...
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/setup.sh
if [ ! -f build/build.ninja ]; then
  meson setup build --buildtype=release >/dev/null
fi
ninja -C build >/dev/null
# lavapipe warns when XDG_RUNTIME_DIR is unset (headless machines, CI).
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  export XDG_RUNTIME_DIR="$(mktemp -d)"
fi
exec ./build/morphtable "$@"
