#!/usr/bin/env bash
# Short fuzzing runs of every target (or of those named), each for SECONDS (default 30),
# with debug assertions and overflow checks on. Not part of .ci/run: run it by hand or on a
# schedule. Needs the nightly toolchain and cargo-fuzz (cargo install cargo-fuzz).
#
#   fuzz/run.sh              # every target, 30 s each
#   fuzz/run.sh 600 stl obj  # two targets, 10 min each
#
# New inputs that grow coverage go to fuzz/corpus/<target>/ (not in git); a crash is saved
# to fuzz/artifacts/<target>/ and ends the run with a non-zero exit.
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-30}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(model_loader stl obj mesh_contact)
fi
cargo +nightly fuzz build
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    echo "== $t: ${seconds} s"
    cargo +nightly fuzz run "$t" "corpus/$t" "seeds/$t" -- \
        -max_total_time="$seconds" -max_len=16384 -timeout=10 -rss_limit_mb=4096 \
        -print_final_stats=1 2>&1 | grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ *DONE)|ERROR|panicked|SUMMARY" || true
    # grep's own status is not the run's: a crash leaves an artifact
    if compgen -G "artifacts/$t/*" > /dev/null; then
        echo "$t: crash saved in fuzz/artifacts/$t/" >&2
        exit 1
    fi
done
