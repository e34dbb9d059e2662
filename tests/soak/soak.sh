#!/usr/bin/env bash
# Soak: the side-scan pipeline (sss_soak.toml, an hour of survey) at full speed, its resident
# memory sampled every 0.5 s of wall time, then plotted against survey time
# (docs/images/soak_rss.png; matplotlib in a venv of its own). Not run in CI.
#   bash tests/soak/soak.sh [--set KEY=VALUE ...]
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
out=out/soak
mkdir -p "$out"
samples="$out/rss.csv"
echo "wall_s,rss_mib,progress" > "$samples"
target/release/sonarflow run tests/soak/sss_soak.toml --metrics-json "$out/metrics.json" "$@" \
    > "$out/stdout.txt" 2> "$out/stderr.txt" &
pid=$!
t0=$(date +%s.%N)
while kill -0 "$pid" 2> /dev/null; do
    rss=$(awk '/^VmRSS:/ {print $2 / 1024}' "/proc/$pid/status" 2> /dev/null || true)
    now=$(date +%s.%N)
    [ -n "$rss" ] && echo "$(echo "$now - $t0" | bc),$rss," >> "$samples"
    sleep 0.5
done
wait "$pid"
echo "run: $(grep -E '^graph' "$out/stdout.txt" || true)"
grep -E "precision|P  " "$out/stdout.txt" || true
python3 -m venv "$out/venv" > /dev/null
"$out/venv/bin/pip" install --quiet matplotlib
"$out/venv/bin/python" - "$out" <<'PY'
import csv, json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/rss.csv")))
wall = [float(r["wall_s"]) for r in rows]
rss = [float(r["rss_mib"]) for r in rows]
m = json.load(open(f"{out}/metrics.json"))
pings = next(n["messages_out"] for n in m["nodes"] if n["node"] == "blind_zone")
survey_min = pings / 12.0 / 60.0  # 12 pings per second of survey
scale = survey_min / max(wall[-1], 1e-9)
t = [w * scale for w in wall]
lost = sum(e["dropped"] + e["undelivered"] for e in m["edges"])
fig, ax = plt.subplots(figsize=(8, 4))
ax.plot(t, rss, label="resident memory of the run (VmRSS)")
ax.set_xlabel("survey time (min), from the pings emitted")
ax.set_ylabel("resident memory (MiB)")
ax.set_ylim(0, max(rss) * 1.3)
ax.set_title(f"side-scan pipeline, {survey_min:.0f} min of survey at full speed "
             f"({m['wall_s']:.0f} s wall), {lost} messages lost")
ax.grid(True, alpha=0.3)
ax.legend(loc="lower right")
fig.tight_layout()
fig.savefig("docs/images/soak_rss.png", dpi=110)
third = len(rss) // 3
print(f"survey {survey_min:.1f} min in {m['wall_s']:.1f} s; RSS first third max {max(rss[:third]):.0f} MiB, "
      f"last third max {max(rss[-third:]):.0f} MiB, peak {m.get('peak_rss_mib')} MiB; lost {lost}")
PY
