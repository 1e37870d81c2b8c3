#!/usr/bin/env bash
# Sets up, builds and runs every test: unit + render suites (warnings as errors), both suites
# again under ASan+UBSan, and short bounded fuzz runs of every loader and parser. Ends with "N passed, N failed".
#   FUZZ_SECONDS=N  seconds per fuzz target (default 10; 0 skips fuzzing)
set -uo pipefail
cd "$(dirname "$0")/.."

./scripts/setup.sh || { echo "setup failed"; echo "0 passed, 1 failed"; exit 1; }
# Optional test tools (the Khronos glTF validator for tests/test_export.c, via npm, cached); never fatal:
# without them those checks are skipped.
./scripts/install-test-tools.sh || true
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  export XDG_RUNTIME_DIR="$(mktemp -d)"
fi
jobs=$(nproc)
passed=0
failed=0
skipped=0

# meson_suite DIR [meson test args...]: runs the tests and adds meson's summary to the totals.
meson_suite() {
  local dir=$1; shift
  local log; log=$(mktemp)
  meson test -C "$dir" --print-errorlogs --num-processes "$jobs" "$@" 2>&1 | tee "$log"
  local ok fail skip tout xpass
  ok=$(awk '/^Ok:/{print $2}' "$log"); fail=$(awk '/^Fail:/{print $2}' "$log")
  skip=$(awk '/^Skipped:/{print $2}' "$log"); tout=$(awk '/^Timeout:/{print $2}' "$log")
  xpass=$(awk '/^Unexpected Pass:/{print $3}' "$log")
  if [ -z "$ok" ]; then
    echo "test.sh: meson test in $dir printed no summary" >&2
    failed=$((failed + 1))
  else
    passed=$((passed + ok)); failed=$((failed + ${fail:-0} + ${tout:-0} + ${xpass:-0}))
    skipped=$((skipped + ${skip:-0}))
  fi
  rm -f "$log"
}

# configure DIR ARGS...: sets up a build folder once, or reconfigures it with ARGS.
configure() {
  local dir=$1; shift
  if [ -f "$dir/build.ninja" ]; then
    meson configure "$dir" "$@" >/dev/null
  else
    meson setup "$dir" "$@" >/dev/null
  fi
}

# Each step says when it starts (seconds since the script began), so a slow CI run shows where.
step() { printf '\n=== %s (at %ds)\n' "$*" "$SECONDS"; }

step "build (warnings are errors)"
if configure build-test -Dwerror=true && ninja -C build-test; then
  step "unit and render tests"
  meson_suite build-test
else
  echo "test.sh: build failed"; failed=$((failed + 1))
fi

step "unit, render and interaction tests under AddressSanitizer + UndefinedBehaviorSanitizer"
if configure build-asan -Dwerror=true -Db_sanitize=address,undefined -Db_lundef=false \
     && ninja -C build-asan; then
  # The unit suite and the render suite (renderer, interaction, recording, export and the
  # binary's command line on lavapipe) in one run, so that the two cores stay busy to the end,
  # with the soak short: memory errors and leaks over ~15 s of random multi-finger sessions.
  # LeakSanitizer runs at every exit: sanitizer builds keep the Vulkan driver mapped
  # (src/render/render_pin.c), so tests/lsan.supp needs no entry for it. The normal build runs
  # the soak for 60 s with the RSS and frame-time bounds.
  MORPHTABLE_SOAK_SECONDS=15 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 meson_suite build-asan --suite unit --suite render
else
  echo "test.sh: sanitizer build failed"; failed=$((failed + 1))
fi

fuzz_seconds=${FUZZ_SECONDS:-10}
if [ "$fuzz_seconds" -gt 0 ]; then
  step "fuzzing each loader for ${fuzz_seconds}s"
  # The whole library is instrumented for coverage (fuzzer-no-link), not only the harnesses.
  if CC=clang CXX=clang++ configure build-fuzz -Dfuzz=true -Dtests=disabled -Dwindow=disabled \
       -Db_sanitize=address,undefined -Db_lundef=false \
       -Dc_args=-fsanitize=fuzzer-no-link -Dcpp_args=-fsanitize=fuzzer-no-link \
       && ninja -C build-fuzz; then
    ran=0
    for exe in build-fuzz/tests/fuzz/fuzz_*; do
      [ -f "$exe" ] && [ -x "$exe" ] || continue
      ran=$((ran + 1))
      name=${exe##*/fuzz_}
      corpus=$(mktemp -d)
      [ -d "tests/fuzz/corpus/$name" ] && cp -r "tests/fuzz/corpus/$name/." "$corpus/"
      if "$exe" -max_total_time="$fuzz_seconds" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
           -print_final_stats=0 "$corpus" >"$corpus.log" 2>&1; then
        echo "fuzz $name: ok ($(grep -c . "$corpus.log") log lines)"
        passed=$((passed + 1))
      else
        echo "fuzz $name: FAILED"; tail -n 40 "$corpus.log"; failed=$((failed + 1))
      fi
      rm -rf "$corpus" "$corpus.log"
    done
    if [ "$ran" -eq 0 ]; then
      echo "test.sh: no fuzz targets were built"; failed=$((failed + 1))
    fi
  else
    echo "test.sh: fuzz build failed"; failed=$((failed + 1))
  fi
fi

echo
echo "(all steps: ${SECONDS}s)"
echo "$passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
