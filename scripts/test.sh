#!/usr/bin/env bash
# Runs every test suite: the C++ layout check (scripts/format.sh --check), the C++ unit
# tests (ctest), the Python API (pytest with Debian's /usr/bin/python3), the add-on inside
# Blender (pytest in Debian's blender -b, then in each bpy module under build/bpy-*) and a short
# fuzz run. Prints each runner's summary line and
# exits non-zero when any suite fails. Expects scripts/setup.sh to have run.
set -uo pipefail
cd "$(dirname "$0")/.."
mkdir -p build/test-logs
status=0
summary=()

run_suite() {  # name, log file, command...
  local name=$1 log=$2
  shift 2
  echo "=== $name"
  "$@" 2>&1 | tee "$log"
  local code=${PIPESTATUS[0]}
  [ "$code" -eq 0 ] || status=1
  summary+=("$name: exit $code")
}

run_suite "format (.clang-format)" build/test-logs/format.log bash scripts/format.sh --check
run_suite "ctest" build/test-logs/ctest.log ctest --test-dir build --output-on-failure -j"$(nproc)"
run_suite "pytest (python API)" build/test-logs/pytest.log /usr/bin/python3 -m pytest tests/python -q -p no:cacheprovider
# The extension zip that tests/blender/test_install.py installs (reuses build/: no rebuild).
run_suite "package (dist/mend-*.zip)" build/test-logs/package.log bash scripts/package.sh
run_suite "pytest (blender -b)" build/test-logs/blender.log \
  blender -b --factory-startup --python-exit-code 1 -P tests/blender/run.py -- -q -p no:cacheprovider

# The same add-on suite in each Blender-as-a-module under build/bpy-<version> (scripts/setup.sh),
# with that venv's Python (Debian's /usr/bin/python3 3.11 underneath).
bpy_logs=()
for venv in build/bpy-*/; do
  [ -x "$venv/bin/python" ] || continue
  version=$(basename "$venv")
  bpy_logs+=("build/test-logs/$version.log")
  run_suite "pytest ($version module)" "build/test-logs/$version.log" \
    "$venv/bin/python" tests/blender/run.py -q -p no:cacheprovider
done

# A short fuzz run (20 s per libFuzzer target, plus the clang build into build-fuzz/ the first
# time) when clang and libFuzzer are installed; MEND_FUZZ_SECONDS=0 skips it. The longer run
# is documented in docs/robustness.md.
FUZZ_SECONDS=${MEND_FUZZ_SECONDS:-20}
if [ "$FUZZ_SECONDS" != "0" ] && command -v clang++ >/dev/null &&
    echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' |
    clang++ -x c++ -fsanitize=fuzzer -o /dev/null - 2>/dev/null; then
  run_suite "fuzz (${FUZZ_SECONDS} s each)" build/test-logs/fuzz.log bash scripts/fuzz.sh "$FUZZ_SECONDS"
else
  echo "=== fuzz: skipped (needs clang and libclang-rt-14-dev, or MEND_FUZZ_SECONDS=0)"
fi

echo "=== summary"
tail -1 build/test-logs/format.log
grep -h -E "tests passed|tests failed" build/test-logs/ctest.log | tail -1
tail -1 build/test-logs/package.log
grep -h -E "^[=]* ?[0-9]+ (passed|failed)|(passed|failed|error).* in [0-9.]+s" build/test-logs/pytest.log | tail -1
grep -h -E "^[=]* ?[0-9]+ (passed|failed)|(passed|failed|error).* in [0-9.]+s" build/test-logs/blender.log | tail -1
for log in "${bpy_logs[@]}"; do
  grep -h -E "^[=]* ?[0-9]+ (passed|failed)|(passed|failed|error).* in [0-9.]+s" "$log" | tail -1
done
grep -h -E "^fuzz_[a-z]+: (ok|FAILED)" build/test-logs/fuzz.log 2>/dev/null
printf '%s\n' "${summary[@]}"
exit $status
