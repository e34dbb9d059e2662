#!/usr/bin/env bash
# The shipped graphs' output files, hashed: `tests/golden/outputs.sh` prints one
# `sha256  graph/file` line per file written; `tests/golden/outputs.sh --check` compares them with
# `tests/golden/outputs.sha256` and exits 1 on any difference. Maps, observer lists (in the PNGs
# and evaluation JSON), evaluation JSON, TUM files, CSV, GeoJSON and MCAP recordings are covered.
# Graphs on ../shared/data are run only where that data is present (and said so). Lines of the
# pinned file that start with `#` say why a hash changed.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${SONARFLOW_BIN:-target/release/sonarflow}
[ -x "$bin" ] || cargo build --release --quiet
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
data=../shared/data

run() { # name, graph, extra args...
  local name=$1 graph=$2
  shift 2
  mkdir -p "$out/$name"
  "$bin" run "$graph" --quiet "$@" >"$out/$name.log" 2>&1 || {
    echo "FAILED: $graph" >&2
    cat "$out/$name.log" >&2
    exit 1
  }
}

run sss graphs/sss_landmarks.toml --set vars.out="$out/sss"
run msis graphs/msis_fastslam.toml --set vars.out="$out/msis"
run msis_features graphs/msis_features.toml --set vars.out="$out/msis_features"
run record graphs/sim_sidescan_record.toml --set record.path="$out/record/sim_sidescan.mcap"
run replay graphs/mcap_replay.toml --set replay.path="$out/record/sim_sidescan.mcap" \
  --set waterfall.path="$out/replay/replay_waterfall.png"
run sim_waterfall graphs/sim_waterfall.toml --set waterfall.path="$out/sim_waterfall/sim_waterfall.png"
run topside graphs/sss_vehicle_topside.toml --set vars.out="$out/topside" --set vars.foxglove_port=0
run fls_ps graphs/fls_ps_tank.toml --set vars.out="$out/fls_ps"
run msis_pier_usbl graphs/msis_pier_usbl.toml --set vars.out="$out/msis_pier_usbl"
run msis_pier_dr graphs/msis_pier_dr.toml --set vars.out="$out/msis_pier_dr"
run msis_pier_features graphs/msis_pier_features.toml --set vars.out="$out/msis_pier_features"
if [ -d "$data" ]; then
  run sss_xtf graphs/sss_xtf.toml --set vars.out="$out/sss_xtf"
  run sss_humminbird graphs/sss_humminbird.toml --set vars.out="$out/sss_humminbird"
  run xtf_waterfall graphs/xtf_waterfall.toml --set waterfall.path="$out/xtf_waterfall/xtf_waterfall.png"
  run oculus_fan graphs/oculus_fan.toml --set fan.path="\"$out/oculus_fan/fan_{n}.png\""
else
  echo "skipping the real-log graphs: $data is absent" >&2
fi

list=$(cd "$out" && find . -type f -not -name '*.log' | sort | xargs sha256sum | sed 's# \./# #')
if [ "${1:-}" = "--check" ]; then
  if [ -d "$data" ]; then
    expected=$(grep -v '^#' tests/golden/outputs.sha256)
  else
    expected=$(grep -v '^#' tests/golden/outputs.sha256 | grep -v -E ' (sss_xtf|sss_humminbird|xtf_waterfall|oculus_fan)/')
  fi
  if diff <(echo "$expected") <(echo "$list"); then
    echo "golden outputs: $(echo "$list" | wc -l) files identical"
  else
    echo "golden outputs differ (< pinned, > now)" >&2
    exit 1
  fi
else
  echo "$list"
fi
