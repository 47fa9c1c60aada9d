#!/bin/bash
# Whole commands, in alternating runs: `hollowface print HEIGHTMAP.png` against fogleman/hmm making the same
# object (same size in pixels, depth, error and base) from the same file, on the shared height maps.
#
#   HOLLOWFACE_HMM=/path/to/hmm benches/print_vs_hmm.sh [ROUNDS] [OUT.tsv]
#
# Each round runs every case with both commands, hollowface first in odd rounds and hmm first in even ones,
# and records the wall time and peak resident memory (`/usr/bin/time -f "%e %M"`); the summary gives, per
# case, the medians and the median of the per-round ratios. Needs a release build and ../shared/data/relief.
#
# The pair, on the Prusa MK4 profile (bed 250 × 210 mm): `print` fits an n × n map to 210 mm, so one pixel is
# c = 210 / (n − 1) mm, the depth is 1/40 of the height (5.25 mm), the plate 2 mm, and the default top error
# tan(2.5°) × 0.4 mm (the nozzle) = 0.017464 mm. hmm works in pixels, its heights 0 … 1 times `-z`: the same
# object is `-z` = 5.25 / c = 0.025 (n − 1), `-e` = 0.017464 / 5.25 = 0.0033265 (its error is a fraction of
# the full range, as `-b` is), `-b` = 2 / 5.25. The fine case asks `--max-error-mm 0.000525`, `-e 0.0001`.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
H=${HOLLOWFACE:-$ROOT/target/release/hollowface}
HMM=${HOLLOWFACE_HMM:?set HOLLOWFACE_HMM to a build of fogleman/hmm}
D=${HOLLOWFACE_SHARED_DATA:-$ROOT/../shared/data}/relief
R=${1:-5}
OUT=${2:-$(mktemp /tmp/print-vs-hmm.XXXX.tsv)}
T=$(mktemp -d /tmp/print-vs-hmm.XXXX)
trap 'rm -rf "$T"' EXIT
CASES="hm1024|hm1024.png|1024||0.0033265480 hm2048|hm2048.png|2048||0.0033265480 det1024|det1024.png|1024||0.0033265480 hm2048-fine|hm2048.png|2048|--max-error-mm=0.000525|0.0001"
echo -e "case\tround\ttool\twall_s\tmaxrss_kib" > "$OUT"
timed() { # name round tool command...
    local name=$1 round=$2 tool=$3; shift 3
    /usr/bin/time -f "%e %M" -o "$T/t" "$@" > /dev/null 2>&1
    read -r w m < <(tail -1 "$T/t")
    echo -e "$name\t$round\t$tool\t$w\t$m" >> "$OUT"
}
for r in $(seq 1 "$R"); do
    for c in $CASES; do
        IFS='|' read -r name file n extra e <<< "$c"
        z=$(awk "BEGIN { print 0.025 * ($n - 1) }")
        b=$(awk "BEGIN { print 2 / 5.25 }")
        # shellcheck disable=SC2086
        ours() { timed "$name" "$r" hollowface "$H" print "$D/$file" --profile prusa-mk4 $extra -q -o "$T/h.stl"; }
        theirs() { timed "$name" "$r" hmm "$HMM" "$D/$file" "$T/m.stl" -z "$z" -e "$e" -b "$b" -q; }
        if (( r % 2 )); then ours; theirs; else theirs; ours; fi
    done
done
python3 - "$OUT" <<'PY'
import collections, statistics as st, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
runs = collections.defaultdict(dict)
for case, r, tool, wall, rss in rows:
    runs[(case, int(r))][tool] = (float(wall), int(rss))
for case in dict.fromkeys(c for c, _ in runs):
    pairs = [v for (c, _), v in sorted(runs.items()) if c == case and len(v) == 2]
    ratio = [v["hollowface"][0] / v["hmm"][0] for v in pairs]
    med = lambda tool: st.median(v[tool][0] for v in pairs)
    rss = lambda tool: max(v[tool][1] for v in pairs) / 1024
    print(f"{case}: {len(pairs)} rounds, hollowface {med('hollowface'):.3f} s, hmm {med('hmm'):.3f} s, "
          f"median ratio {st.median(ratio):.2f} ({min(ratio):.2f}-{max(ratio):.2f}); "
          f"peak {rss('hollowface'):.0f} MiB against {rss('hmm'):.0f} MiB")
PY
echo "runs in $OUT"
