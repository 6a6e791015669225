#!/usr/bin/env bash
# The planner node's soak (docs/dds.md, "Soak"): 30 minutes at 10 Hz with 100 vehicles, the
# source restarted every minute, 1,000 malformed samples every 30 s, a source writing at 100 Hz
# and a vehicle that appears and disappears every other frame. Checks: no crash, the planner's
# memory after the last minute within 5 % of after the first, every malformed sample counted,
# the decision stream never silent for longer than its 0.5 s deadline.
#   scripts/dds_soak.sh [BUILD] [dds_soak options, e.g. --minutes 5]
# Summary JSON in out/bench/dds_soak.json; exit 1 when a check fails.
set -euo pipefail
build=${1:-build}
shift || true
bin="$build/bench/dds_soak"
if [ ! -x "$bin" ]; then
  echo "dds_soak.sh: $bin is not built (make build, with benchmarks on)" >&2
  exit 2
fi
mkdir -p out/bench
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg); commit $(git rev-parse --short HEAD 2>/dev/null || echo ?)"
status=0
"$bin" --out out/bench/dds_soak.json "$@" > out/bench/dds_soak.stdout || status=$?
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - out/bench/dds_soak.json <<'PY' || true
import json, sys
s = json.load(open(sys.argv[1]))
c = s["planner_counters"]
print(f"soak {s['minutes']:g} min, {s['vehicles']} vehicles ({s['model']}): "
      f"{'ok' if s['ok'] else 'FAILED'}")
print(f"  planner alive at the end: {s['planner_alive_at_end']}, exit {s['planner_exit_code']}")
print(f"  RSS after minute 1 {s['rss_after_first_minute_kb']/1024:.1f} MB, at the end "
      f"{s['rss_end_kb']/1024:.1f} MB ({100*s['rss_growth']:+.2f} %), peak {s['peak_rss_kb']/1024:.1f} MB")
print(f"  malformed written {s['malformed_written']}, counted non_finite {s['non_finite_counted']}")
print(f"  decisions {s['decisions']} ({s['fallbacks']} fallbacks), longest silence "
      f"{s['longest_silence_s']:.3f} s, silences over 0.5 s: {s['silences_over_deadline']}")
print(f"  source restarts {s['restarts']}, planner cycles {c.get('cycles')}, max cycle "
      f"{1e3*c.get('max_cycle_s', 0):.1f} ms, vehicle samples {c.get('vehicle_samples')}")
PY
exit $status
