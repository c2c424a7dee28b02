#!/usr/bin/env bash
# Builds the fuzz targets and runs each for a bounded time; fails on any crash, timeout
# (an input that takes over a second) or out-of-memory, and prints the input's path.
#
#   bash fuzz/run.sh [SECONDS_PER_TARGET] [TARGET ...]     # default: 25 s, every target
#
# Works on stable Rust: the targets are built as `cargo fuzz build --sanitizer none` builds
# them, which needs no -Z flag (coverage instrumentation is stable codegen options; only the
# sanitizers are nightly), and cargo-fuzz itself is not needed.
# Before fuzzing, each target runs its saved regressions in tests/fixtures/fuzz/<target>/.
# Extra libFuzzer flags can be given in FUZZ_FLAGS, e.g. FUZZ_FLAGS=-runs=100000.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-25}
shift || true
if [ $# -gt 0 ]; then
    targets=("$@")
else
    targets=(dsl toml csv model)
fi
case $seconds in
    '' | *[!0-9]*)
        echo "usage: bash fuzz/run.sh [SECONDS_PER_TARGET] [TARGET ...]" >&2
        exit 2
        ;;
esac

if ! command -v cargo >/dev/null 2>&1; then
    echo "cargo is not installed; fuzzing needs a Rust toolchain (rustup.rs)" >&2
    exit 1
fi
bash fuzz/seed.sh

# One build for every target: they share all their dependencies. This is the build
# `cargo fuzz build --sanitizer none` runs (cargo-fuzz 0.13's flags: libFuzzer's coverage
# instrumentation, `--cfg fuzzing`, for the host triple named explicitly so that build
# scripts stay uninstrumented, in release with the assertions fuzz/Cargo.toml turns on),
# without installing cargo-fuzz, which would take a fresh CI machine a minute or two.
# cargo-fuzz's default of one codegen unit makes the targets up to ~3x faster but the
# build several minutes longer; for short runs 16 units are the better deal, for a long
# campaign set FUZZ_CODEGEN_UNITS=1. `cargo fuzz build --sanitizer none` in fuzz/ builds
# the same binaries.
echo "== building the fuzz targets"
host=$(rustc -vV | sed -n 's/^host: //p')
flags="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4"
flags+=" -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table"
flags+=" -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing"
flags+=" -Cllvm-args=-simplifycfg-branch-fold-threshold=0"
case $host in
    *-linux-*) flags+=" -Cllvm-args=-sanitizer-coverage-stack-depth" ;;
esac
flags+=" -Ccodegen-units=${FUZZ_CODEGEN_UNITS:-16}"
RUSTFLAGS="$flags" cargo build --manifest-path fuzz/Cargo.toml --target "$host" --release --bins
bin_dir=fuzz/target/$host/release

status=0
for target in "${targets[@]}"; do
    binary=$bin_dir/$target
    if [ ! -x "$binary" ]; then
        echo "no fuzz target \`$target\` (built: $(ls fuzz/fuzz_targets | sed 's/\.rs$//' | tr '\n' ' '))" >&2
        exit 2
    fi
    case $target in
        dsl) dict=fuzz/task.dict ;;
        *) dict=fuzz/$target.dict ;;
    esac
    artifacts=fuzz/artifacts/$target
    mkdir -p "$artifacts" fuzz/corpus/"$target"
    # Over a second is a timeout and over 2 GB of memory an OOM: both are failures.
    flags=(-timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=2048 -artifact_prefix="$artifacts/")
    fuzz_flags=(-max_len=16384 -dict="$dict" -print_final_stats=1)
    log=$(mktemp)

    regressions=(tests/fixtures/fuzz/"$target"/*)
    if [ -e "${regressions[0]}" ]; then
        echo "== $target: ${#regressions[@]} saved regressions"
        if ! "$binary" "${flags[@]}" "${regressions[@]}" >"$log" 2>&1; then
            tail -n 40 "$log"
            echo "FUZZ FAILURE: target $target fails on a saved regression in tests/fixtures/fuzz/$target/" >&2
            grep -E '^Running: ' "$log" | tail -n 1 >&2 || true
            status=1
            rm -f "$log"
            continue
        fi
    fi

    echo "== $target: fuzzing for ${seconds} s"
    # shellcheck disable=SC2086 # FUZZ_FLAGS is a list of flags
    if "$binary" "${flags[@]}" "${fuzz_flags[@]}" -max_total_time="$seconds" ${FUZZ_FLAGS:-} fuzz/corpus/"$target" >"$log" 2>&1; then
        grep -E '^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)|^Done ' "$log" || true
    else
        tail -n 60 "$log"
        input=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -n 1)
        echo "FUZZ FAILURE: target $target: $(grep -m1 -oE 'deadly signal|timeout|out-of-memory|panicked at [^ ]+' "$log" || echo 'exit status non-zero')" >&2
        echo "the failing input: ${input:-(not written; see the log above)}" >&2
        echo "reproduce: $binary ${input:-<input>}" >&2
        status=1
    fi
    rm -f "$log"
done
exit "$status"
