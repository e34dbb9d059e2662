#!/usr/bin/env bash
# A fuzzing campaign: every target (or those named after SECONDS) for SECONDS each (default
# 1800), one after the other, each
# corpus seeded with the real files of ../../shared/data where there are any. Prints, per
# target, libFuzzer's last status line (runs, coverage, features, corpus) and any crash, and
# keeps the logs in campaign/. Needs a nightly toolchain and `cargo install cargo-fuzz`.
#   cd fuzz && ./campaign.sh 1800
#   cd fuzz && ./campaign.sh 1800 xtf sl2 & ./campaign.sh 1800 cbor mcap   # two cores
set -uo pipefail
cd "$(dirname "$0")"
secs=${1:-1800}
shift || true
targets=${*:-xtf sl2 humminbird imagenex852 oculus ping cbor zenoh_sample mcap}
data=../../shared/data
mkdir -p campaign
cargo +nightly fuzz build -O 2>&1 | tail -1
seed() { # target, then folders and files of real data
    local t=$1; shift
    mkdir -p "corpus/$t"
    for s in "$@"; do
        [ -e "$s" ] || continue
        find "$s" -type f -size -8M -exec cp -n {} "corpus/$t/" \; 2>/dev/null
    done
}
seed xtf "$data/xtf"
seed sl2 "$data/sl2"
seed humminbird "$data/humminbird"
seed imagenex852 "$data/imagenex852"
seed oculus "$data/oculus"
seed mcap ../tests/golden 2>/dev/null
for t in $targets; do
    mkdir -p "corpus/$t"
    log="campaign/$t.log"
    cargo +nightly fuzz run -O "$t" "corpus/$t" -- -max_total_time="$secs" -rss_limit_mb=2048 \
        -max_len=1048576 > "$log" 2>&1
    status=$?
    last=$(grep -E "^#[0-9]+" "$log" | tail -1)
    echo "$t: exit $status: $last"
    grep -E "^==[0-9]+==ERROR|panicked|deadly signal|Test unit written" "$log" | head -5
done
