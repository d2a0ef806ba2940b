#!/usr/bin/env bash
# Builds the libFuzzer targets with clang into build-fuzz/ (ASan + UBSan + coverage) and runs
# each for SECONDS (default 30) from the seeds in tests/fuzz_corpus/. Exits non-zero when a
# fuzzer finds a crash, a leak, a hang or an invariant violation; the reproducer is written to
# build-fuzz/artifacts/<fuzzer>/ and the command to replay it is printed.
#
#   scripts/fuzz.sh            # 30 s per fuzzer (what scripts/test.sh runs, with 20 s)
#   scripts/fuzz.sh 1800       # the longer run (docs/robustness.md)
#   FUZZERS=fuzz_ply scripts/fuzz.sh 60
#
# Needs clang and libFuzzer (Debian: clang, libclang-rt-14-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_FUZZER=${1:-${FUZZ_SECONDS:-30}}
FUZZERS=${FUZZERS:-"fuzz_ply fuzz_pipeline"}
BUILD=build-fuzz
JOBS=${FUZZ_BUILD_JOBS:-$(nproc)}

CXX_CLANG=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$CXX_CLANG" ]; then
  echo "fuzz: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2
  exit 2
fi
if ! echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' |
    "$CXX_CLANG" -x c++ -fsanitize=fuzzer -o /dev/null - 2>/dev/null; then
  echo "fuzz: $CXX_CLANG cannot link -fsanitize=fuzzer (apt-get install libclang-rt-14-dev)" >&2
  exit 2
fi

echo "fuzz: building into $BUILD with $CXX_CLANG"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER="$CXX_CLANG" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMEND_BUILD_FUZZERS=ON -DMEND_BUILD_TESTS=OFF -DMEND_BUILD_PYTHON=OFF >/dev/null
cmake --build "$BUILD" -j"$JOBS" --target $FUZZERS

# TBB and OpenVDB keep process-lifetime allocations: report leaks only in our code paths.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:suppressions=$PWD/tests/fuzz_corpus/ubsan.supp}
status=0
for fuzzer in $FUZZERS; do
  seeds=tests/fuzz_corpus/${fuzzer#fuzz_}
  corpus=$BUILD/corpus/$fuzzer
  artifacts=$BUILD/artifacts/$fuzzer/
  mkdir -p "$corpus" "$artifacts"
  [ -d "$seeds" ] && cp -n "$seeds"/* "$corpus"/ 2>/dev/null || true
  dict=()
  [ -f "tests/fuzz_corpus/${fuzzer#fuzz_}.dict" ] && dict=(-dict="tests/fuzz_corpus/${fuzzer#fuzz_}.dict")
  echo "=== $fuzzer: ${SECONDS_PER_FUZZER} s from $(ls "$corpus" | wc -l) inputs"
  log=$BUILD/$fuzzer.log
  if "$BUILD/bin/$fuzzer" -max_total_time="$SECONDS_PER_FUZZER" -timeout=20 -rss_limit_mb=2048 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts" "${dict[@]}" "$corpus" >"$log" 2>&1; then
    grep -E "^stat::number_of_executed_units|^#[0-9]+.*DONE" "$log" | tail -2
    echo "$fuzzer: ok ($(grep -oE 'number_of_executed_units: [0-9]+' "$log" | grep -oE '[0-9]+') runs)"
  else
    status=1
    tail -40 "$log"
    echo "$fuzzer: FAILED; reproduce with: $BUILD/bin/$fuzzer $(ls -t "$artifacts" | head -1 | sed "s|^|$artifacts|")"
  fi
done
exit $status
