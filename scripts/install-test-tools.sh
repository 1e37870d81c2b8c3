#!/usr/bin/env bash
# Installs the optional test tools (the Khronos glTF Validator, npm gltf-validator) into a cache folder; never fatal.
# The folder: $MORPHTABLE_TEST_TOOLS, else ${XDG_CACHE_HOME:-$HOME/.cache}/morphtable-test-tools (tests/test_export.c
# looks in the same place). Without npm, or when the install fails, the tests that need the tool are skipped.
set -uo pipefail

dir=${MORPHTABLE_TEST_TOOLS:-${XDG_CACHE_HOME:-$HOME/.cache}/morphtable-test-tools}
if [ -f "$dir/node_modules/gltf-validator/package.json" ]; then
  exit 0
fi
if ! command -v npm >/dev/null 2>&1 || ! command -v node >/dev/null 2>&1; then
  echo "install-test-tools: node/npm not found: the glTF validator test will be skipped" >&2
  exit 0
fi
echo "install-test-tools: installing gltf-validator into $dir" >&2
if mkdir -p "$dir" && npm install --prefix "$dir" --no-audit --no-fund --no-save --loglevel=error gltf-validator >/dev/null; then
  exit 0
fi
echo "install-test-tools: npm install gltf-validator failed: the glTF validator test will be skipped" >&2
exit 0
