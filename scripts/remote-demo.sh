#!/usr/bin/env bash
# The remote cell demo: the welder's station and the robot cell as two hosts, across an emulated
# network, secured. Three network namespaces besides the fake rig's cameras:
#   operator  (fake-rig's client namespace, 198.51.100.17): cameras -> tracker -> poselinksink
#             (pipelines/operator.pipeline), netsim in the link as WAN says;
#   cell      (sgremote-cell, 198.51.100.18 towards the operator, 203.0.113.1 towards the
#             controller): poselinksrc -> posefilter -> rsisink (pipelines/gateway.pipeline),
#             and the clock the operator follows;
#   controller (sgremote-ctl, 203.0.113.2): krc4-sim, and an attacker without the key sending
#             forged pose packets to the gateway (scripts/forge-packets.py).
# The scene, the engage instant and the hidden marker are the virtual cell demo's
# (scripts/virtual-cell-demo.sh), so the figures compare. Besides, the link between the operator
# and the cell is cut for 1 s, 0.8 s after engage: the robot halts smoothly and holds, and follows
# again only after the controller's engage input goes down and up again, 7.3 s after the cut,
# never by itself when the link comes back. The cut comes as the hand slows down (76 mm/s) and
# the robot runs on for ~0.3 s on the prediction before it halts; 7 s is the figure-eight's
# period: at the re-engage the hand is back where the robot stopped, so the re-anchored robot
# keeps the virtual cell demo's margin inside rsisink's box. Then its summary (cell-report, from the
# operator's poses and the robot's log) and the link's: poses lost and bridged, late answers,
# forged packets dropped, the clock error.
#
#   bash scripts/remote-demo.sh                  # WAN=wan, results in /tmp/sensorguide-remote
#   WAN=lan OUT=/some/dir bash scripts/remote-demo.sh
#   WAN=metro DEMO_SECONDS=30 bash scripts/remote-demo.sh   # 30 s engaged
#
# WAN: off, lan, metro, wan (lib/link/link_profile.h). Needs root (network namespaces).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD=${BUILD:-$ROOT/build}
OUT=${OUT:-/tmp/sensorguide-remote}
WAN=${WAN:-wan}
DEMO_SECONDS=${DEMO_SECONDS:-17}
case "$WAN" in off | lan | metro | wan) ;; *)
  echo "remote-demo: WAN=$WAN: use off, lan, metro or wan" >&2
  exit 2
  ;;
esac
if [ "$(id -u)" != 0 ]; then
  echo "remote-demo: needs root: the operator, the cell and the controller each get a network namespace" >&2
  exit 2
fi
# The virtual cell demo's scene (scripts/lib/demo.sh says why): the figure-eight, engaged at its
# centre crossing, the marker hidden for 1 s.
. scripts/lib/demo.sh
# The link cut (trajectory time, s) for each engage choice; the re-engage 7.3 s later.
declare -A CUT_AT=([10.5]=11.3 [17.5]=18.3)
# The profile's mean one-way delay (lib/link/link_profile.h), for the following error at it.
declare -A ONE_WAY=([off]=0 [lan]=0 [metro]=5 [wan]=25)
ONE_WAY_MS=${ONE_WAY[$WAN]}
REENGAGE_AFTER=7.3

demo_build
rm -rf "$OUT"
mkdir -p "$OUT/gateway"
# The link's key: made here for the demo; on real hosts, once, copied to both (docs/remote.md).
(umask 077 && head -c 30 /dev/urandom | od -An -tx1 -v | tr -d ' \n' > "$OUT/link.key")
demo_cpus

cat > "$OUT/hosts.sh" <<INNER
set -u
cd "$ROOT"
. scripts/lib/demo.sh
SG="$BUILD/tools/sg-run/sg-run"
CELL=sgremote-cell CTL=sgremote-ctl
pids=()
cleanup() {
  for p in "\${pids[@]}"; do kill -INT \$p 2>/dev/null; done
  for p in "\${pids[@]}"; do wait \$p 2>/dev/null; done
  ip netns del \$CELL 2>/dev/null; ip netns del \$CTL 2>/dev/null
}
trap cleanup EXIT
ip netns del \$CELL 2>/dev/null; ip netns del \$CTL 2>/dev/null
# operator <-> cell, cell <-> controller
ip netns add \$CELL && ip netns add \$CTL
ip link add op-cell type veth peer name cell-op netns \$CELL
ip addr add 198.51.100.17/30 dev op-cell && ip link set op-cell up
ip -n \$CELL addr add 198.51.100.18/30 dev cell-op && ip -n \$CELL link set cell-op up
ip -n \$CELL link set lo up
ip -n \$CELL link add cell-ctl type veth peer name ctl-cell netns \$CTL
ip -n \$CELL addr add 203.0.113.1/30 dev cell-ctl && ip -n \$CELL link set cell-ctl up
ip -n \$CTL addr add 203.0.113.2/30 dev ctl-cell && ip -n \$CTL link set ctl-cell up
ip -n \$CTL link set lo up

# The gateway first: the operator follows its clock.
ip netns exec \$CELL "\$SG" --stats "$OUT/gateway/stats.txt" --duration 120 pipelines/gateway.pipeline \\
    KEY="$OUT/link.key" OUT="$OUT/gateway" RSI_ADDRESS=203.0.113.1 CONTROLLER=203.0.113.2 \\
    REGISTRATION=data/virtual-cell/registration.yml LINK_EMULATION=$WAN \\
    RSI_OPTIONS="cycle-log=$OUT/cycles.csv $RSI_CPU" ${GATEWAY_VARS:-} > "$OUT/gateway.log" 2>&1 &
gw=\$!; pids+=(\$gw)
ip netns exec \$CELL bash -c ". scripts/lib/demo.sh; wait_for_udp_port 49152" ||
  { echo "the gateway did not start: see $OUT/gateway.log" > "$OUT/krc4-sim.log"; echo 1 > "$OUT/krc4-sim.rc"; exit 1; }
"\$SG" --stats "$OUT/stats.txt" --latency "$OUT/latency.csv" --duration 120 \\
    pipelines/operator.pipeline CELL_HOST=198.51.100.18 KEY="$OUT/link.key" OUT="$OUT" \\
    LINK_EMULATION=$WAN PICTURE_SINK="videorate ! video/x-raw,framerate=1/1 ! videoconvert
      ! pngenc snapshot=false ! multifilesink location=$OUT/picture-%05d.png" \\
    > "$OUT/operator.log" 2>&1 &
op=\$!; pids+=(\$op)
wait_for_line "$OUT/operator.log" '] cam' \$op
if ! e=\$(engage_cycle "$OUT/truth.csv" "$ENGAGE_LIST" 500 2>"$OUT/krc4-sim.log"); then
  echo 1 > "$OUT/krc4-sim.rc"
  exit 1
fi
read -r engage engage_at now_ms <<<"\$e"
seconds=\$(( (engage * 4 + $DEMO_SECONDS * 1000 + 999) / 1000 ))
echo "engaged at trajectory time \$engage_at s (krc4-sim cycle \$engage; it started at trajectory time \$now_ms ms)" > "$OUT/engage.txt"
# The link cut (both directions: poses and clock), and the controller's engage input down and up
# again after it.
case \$engage_at in 10.5) cut_at=${CUT_AT[10.5]} ;; *) cut_at=${CUT_AT[17.5]} ;; esac
echo "\$(awk -v c=\$cut_at -v e=\$engage_at 'BEGIN { print c - e, c + $REENGAGE_AFTER - e }')" > "$OUT/outage.txt"
( sleep \$(awk -v c=\$cut_at -v n=\$now_ms 'BEGIN { printf "%.3f", c - n / 1000 }')
  ip link set op-cell down; sleep 1; ip link set op-cell up ) &
pids+=(\$!)
down=\$(awk -v c=\$cut_at -v n=\$now_ms 'BEGIN { printf "%d", ((c + $REENGAGE_AFTER - 0.5) * 1000 - n) / 4 }')
up=\$(awk -v c=\$cut_at -v n=\$now_ms 'BEGIN { printf "%d", ((c + $REENGAGE_AFTER) * 1000 - n) / 4 }')
ip netns exec \$CTL python3 scripts/forge-packets.py 203.0.113.1 5004 --rate 100 \\
    --seconds \$seconds > "$OUT/forger.log" 2>&1 &
pids+=(\$!)
ip netns exec \$CTL "$BUILD/tools/krc4-sim/krc4-sim" --config rsi/sensorguide.xml \\
    --sensor 203.0.113.1:49152 --seconds \$seconds --engage-at-cycle \$engage \\
    --disengage-at-cycle \$down --engage-at-cycle \$up \\
    --csv "$OUT/robot.csv" --summary "$OUT/robot.txt" $KRC4_CPU > "$OUT/krc4-sim.log" 2>&1
echo \$? > "$OUT/krc4-sim.rc"
wait \${pids[2]} \${pids[3]} 2>/dev/null
kill -INT \$op; wait \$op; echo \$? > "$OUT/operator.rc"
kill -INT \$gw; wait \$gw; echo \$? > "$OUT/gateway.rc"
pids=()
INNER

echo "remote cell demo: link profile $WAN; operator (cameras, tracker) -> cell gateway (filter, rsisink) <-> KRC4 emulator, each its own host; files in $OUT"
"$BUILD/tools/fake-rig/fake-rig" $RIG_CPU --quiet --truth "$OUT/truth.csv" --hide "$HIDE_AT:1" \
    --trajectory "$TRAJECTORY" -- bash "$OUT/hosts.sh" 2> "$OUT/fake-rig.log" || true

echo
tail -n 1 "$OUT/operator.log" || true
tail -n 1 "$OUT/gateway.log" || true
demo_report --also-lag "$ONE_WAY_MS" || true
# The link, from both ends' stats.
G=$OUT/gateway/stats.txt O=$OUT/stats.txt
sent=$(stats_value "$O" 'poselinksink-stats\.sent')
echo " the link ($WAN):"
printf '  %-37s%s\n' "poses sent / received" "${sent:-?} / $(stats_value "$G" 'poselinksrc-stats\.poses')"
printf '  %-37s%s\n' "lost / dropped out of order" "$(stats_value "$G" 'poselinksrc-stats\.lost') / $(stats_value "$G" 'poselinksrc-stats\.out-of-order') (the filter bridges each gap; halts above)"
printf '  %-37s%s\n' "late RSI answers (gateway)" "$(stats_value "$G" 'rsisink-stats\.late')"
rejected=$(stats_value "$G" 'poselinksrc-stats\.rejected') forged=$(sed -n 's/.*: \([0-9]*\) forged.*/\1/p' "$OUT/forger.log")
if [ -n "$rejected" ] && [ -n "$forged" ] && [ "$rejected" -ge "$forged" ]; then
  printf '  %-37s%s\n' "forged packets dropped" "$forged of $forged sent by the attacker (0 reached the filter)"
  printf '  %-37s%s\n' "  also rejected" "$(( rejected - forged )) duplicates the network made (SRTP's replay check)"
else
  printf '  %-37s%s\n' "forged packets dropped" "${rejected:-?} rejected; the attacker sent ${forged:-?}"
fi
read -r cut_rel re_rel < "$OUT/outage.txt" 2>/dev/null || cut_rel=? re_rel=?
printf '  %-37s%s\n' "link outages" "$(stats_value "$G" 'poselinksrc-stats\.outages') (cut for 1 s at $cut_rel s after engage, re-engaged at $re_rel s)"
# Cycles that followed between the end of the cut and the re-engage: must be none.
awk -F, -v cut="$cut_rel" -v re="$re_rel" '
  NR > 1 && $3 != "disengaged" && !t0 { t0 = $2 }
  NR > 1 && t0 { s = ($2 - t0) / 1e9; if (s >= cut + 1 && s < re - 0.5 && $3 == "tracking") n++ }
  END { printf "  %-37s%d cycles (none: the link alone never re-engages)\n", "followed before the re-engage", n }' \
  "$OUT/cycles.csv" 2>/dev/null || true
ms() { awk -v v="$1" 'BEGIN { if (v == "") print "?"; else printf "%.1f", v }'; }
printf '  %-37s%s\n' "the cell's picture at the station" "$(stats_value "$O" 'timecodelatency-stats\.frames') frames 640x360 VP8, glass-to-glass p50 $(ms "$(stats_value "$O" 'timecodelatency-stats\.latency-p50-ms')"), p95 $(ms "$(stats_value "$O" 'timecodelatency-stats\.latency-p95-ms')"), max $(ms "$(stats_value "$O" 'timecodelatency-stats\.latency-max-ms')") ms ($(stats_value "$O" 'timecodelatency-stats\.unreadable') unreadable); last: $(ls "$OUT"/picture-*.png 2>/dev/null | tail -n 1)"
printf '  %-37s%s\n' "clock error (operator vs gateway)" "max $(awk -v n="$(stats_value "$O" 'poselinksink-stats\.clock-offset-max')" 'BEGIN { printf "%.3f", n / 1e6 }') ms; round trip $(awk -v n="$(stats_value "$O" 'gst-netclock-statistics\.rtt-average')" 'BEGIN { printf "%.3f", n / 1e6 }') ms"
echo "plot: $OUT/demo.png"
rc=0
for p in krc4-sim operator gateway; do
  [ "$(cat "$OUT/$p.rc" 2>/dev/null)" = 0 ] || { echo "$p ended with status $(cat "$OUT/$p.rc" 2>/dev/null || echo '?'): see $OUT/$p.log"; rc=1; }
done
exit $rc
