#!/usr/bin/env bash
# The remote set-up's goals, per network profile, over several runs of scripts/remote-demo.sh
# (three network namespaces, the fake rig, an attacker, a link cut and a fresh engage), side by
# side with the virtual cell demo on one host: following error (zero lag, best lag and that lag),
# poses lost, forged packets sent and rejected, clock error, the picture's glass-to-glass latency.
# Figures only (root). SG_BENCH_RUNS (default 3) runs per profile, SG_BENCH_PROFILES (lan metro
# wan). "lost" includes the ~50 poses of the 1 s link cut; "rejected" beyond "forged" are the
# network's duplicates (SRTP's replay check).
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${SG_BUILD_ROOT:-$root/build}
runs=${SG_BENCH_RUNS:-3}
profiles=${SG_BENCH_PROFILES:-lan metro wan}
[ "$(id -u)" = 0 ] || { echo "bench-remote: needs root (network namespaces)"; exit 1; }
out=$(mktemp -d /tmp/bench-remote-XXXXXX)
. "$root/scripts/lib/demo.sh"  # stats_value
row() {  # NAME DIR LOG
  local zero best lag
  zero=$(sed -n 's/.*following error at zero lag *RMS \([0-9.]*\) mm, max \([0-9.]*\) mm.*/\1 \/ \2/p' "$3")
  best=$(sed -n 's/.*at the best-fit lag *RMS \([0-9.]*\) mm, max [0-9.]* mm at \([-+0-9]*\) ms.*/\1 at \2 ms/p' "$3")
  local g=$2/gateway/stats.txt o=$2/stats.txt
  local forged
  forged=$(sed -n 's/.*: \([0-9]*\) forged.*/\1/p' "$2/forger.log" 2>/dev/null)
  printf '%-8s %-16s %-18s %6s %7s/%-7s %9s %7s/%-7s\n' "$1" "${zero:-?}" "${best:-?}" \
    "$(stats_value "$g" 'poselinksrc-stats\.lost')" "${forged:--}" "$(stats_value "$g" 'poselinksrc-stats\.rejected')" \
    "$(awk -v n="$(stats_value "$o" 'poselinksink-stats\.clock-offset-max')" 'BEGIN { if (n == "") print "-"; else printf "%.3f", n / 1e6 }')" \
    "$(awk -v n="$(stats_value "$o" 'timecodelatency-stats\.latency-p50-ms')" 'BEGIN { if (n == "") print "-"; else printf "%.1f", n }')" \
    "$(awk -v n="$(stats_value "$o" 'timecodelatency-stats\.latency-p95-ms')" 'BEGIN { if (n == "") print "-"; else printf "%.1f", n }')"
}
{
  printf '%-8s %-16s %-18s %6s %15s %9s %15s\n' profile "zero lag mm" "best lag mm" lost \
    "forged/rejected" "clock ms" "video p50/p95"
  for i in $(seq "$runs"); do
    OUT=$out/local-$i BUILD=$build bash "$root/scripts/virtual-cell-demo.sh" > "$out/local-$i.log" 2>&1
    row "one host" "$out/local-$i" "$out/local-$i.log"
    for p in $profiles; do
      WAN=$p OUT=$out/$p-$i BUILD=$build bash "$root/scripts/remote-demo.sh" > "$out/$p-$i.log" 2>&1
      row "$p" "$out/$p-$i" "$out/$p-$i.log"
    done
  done
} | tee "$out/table.txt"
echo "runs in $out"
