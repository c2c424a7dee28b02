#!/usr/bin/env bash
# Fills fuzz/corpus/<target>/ with seed inputs from the bundled tasks and fixtures, and a
# model file trained for the purpose. The corpus directories are gitignored: they are made
# here, and the fuzzer adds what it finds to them. Safe to run again.
#
#   bash fuzz/seed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
corpus=fuzz/corpus
mkdir -p "$corpus"/{dsl,toml,csv,model}
shopt -s nullglob globstar

# Copies a file to a target's corpus under a name made from its path.
seed() {
    local file=$1 target=$2
    cp "$file" "$corpus/$target/seed-$(printf '%s' "$file" | tr '/' '_')"
}

# Files larger than this are not seeds: libFuzzer's default input size is the largest seed's.
max_bytes=16384
small() { [ "$(wc -c <"$1")" -le "$max_bytes" ]; }

# Task files, and the saved regressions of each target.
for file in tasks/*.task tasks/robots/*.task tests/fixtures/**/*.task; do
    small "$file" && seed "$file" dsl
done
for file in tasks/*.toml tests/fixtures/**/*.toml; do
    small "$file" && seed "$file" toml
done
# The other syntax of every clean seed, printed by `taskc fmt` (below, once it is found).
cross_seed() {
    local file out
    for file in "$corpus"/dsl/seed-*; do
        out="$corpus/toml/${file##*/}.toml"
        "${taskc[@]}" fmt --to toml "$file" >"$out" 2>/dev/null || rm -f "$out"
    done
    for file in "$corpus"/toml/seed-*.toml; do
        [[ $file == *.task.toml ]] && continue
        out="$corpus/dsl/${file##*/}.task"
        "${taskc[@]}" fmt --to task "$file" >"$out" 2>/dev/null || rm -f "$out"
    done
}
for target in dsl toml csv model; do
    for file in tests/fixtures/fuzz/"$target"/*; do
        [ -f "$file" ] && small "$file" && seed "$file" "$target"
    done
done

# Demonstrations: the data fixtures whole, and the head of each bundled recording with its
# first frame renamed `goal`, the frame the csv target reads.
for file in tests/fixtures/data/**/*.csv; do
    small "$file" && seed "$file" csv
done
for file in data/*/demo_1.csv data/*/demo_2.csv; do
    name=$(printf '%s' "$file" | tr '/' '_')
    head -n 12 "$file" | sed -E '1s/(valve_goal|object)\./goal./g' >"$corpus/csv/seed-head-$name"
done

# Model files: the valve task's, and two small ones (one semi-tied, one not) trained on the
# Baxter recordings. The release binary is used when it is built, else the debug one.
if [ -x target/release/taskc ]; then
    taskc=(target/release/taskc)
elif [ -x target/debug/taskc ]; then
    taskc=(target/debug/taskc)
else
    taskc=(cargo run --quiet --release --)
fi
cross_seed
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
small_task() { # name alpha
    cat >"$work/$1.task" <<TASK
task $1
dt = 0.1 s
derivatives = 0
state { position = R3 }
frame valve_goal { from = columns }
demos {
  files = "$root/data/baxter_valve/demo_*.csv"
  train = [1, 2]
  columns { position = [x, y, z] }
}
model { k = 2, alpha = $2, init = kbins, seed = 1, hsmm { d_max = 20 steps } }
controller { horizon = 50 steps, r = 9 }
TASK
}
small_task small_tied 1
small_task small_full 0
for task in tasks/valve.task "$work/small_tied.task" "$work/small_full.task"; do
    name=$(basename "$task" .task)
    "${taskc[@]}" train "$task" -o "$work/$name.model.json" >/dev/null
    model="$work/$name.model.json"
    # The compact form, when python is there: the fuzzer mutates fewer bytes of layout.
    if command -v python3 >/dev/null 2>&1; then
        python3 -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1])), separators=(",", ":")))' \
            "$model" >"$work/$name.compact.json"
        model="$work/$name.compact.json"
    fi
    small "$model" && cp "$model" "$corpus/model/seed-$name.json"
    small "$work/$name.model.json" && cp "$work/$name.model.json" "$corpus/model/seed-$name.pretty.json"
done

for target in dsl toml csv model; do
    echo "fuzz/corpus/$target: $(find "$corpus/$target" -type f | wc -l) files"
done
