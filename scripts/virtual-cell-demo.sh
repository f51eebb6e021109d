#!/usr/bin/env bash
# The virtual cell demo: the fake GigE stereo rig (two Aravis fake GigE Vision cameras in their
# own network namespaces, 1920x1200 at 50 fps) -> aravissrc -> arucostereo -> stereotriangulate
# -> posefilter -> rsisink <-> krc4-sim. The marker body moves along a figure-eight with
# rotations (peak ~165 mm/s). A fair, repeatable measurement:
# - the robot engages at a fixed instant of the trajectory (ENGAGE_AT, trajectory time: the
#   figure-eight's centre crossing), whenever the pipeline happened to come up: the engage cycle
#   is computed from the rig's trajectory clock (its ground truth) when krc4-sim starts;
# - the marker is hidden for one second at HIDE_AT (the robot halts smoothly, holds, then
#   re-anchors without a jump); engage pose and hide instant are chosen so that the hand's path
#   stays at least ~65 mm inside rsisink's default box (+-150 x, +-250 y, +-150 z mm around the
#   engage pose, base frame) before and after the re-anchor;
# - sg-run --latency maps every pose to its exposure, so pose errors are against the truth of
#   the instant the cameras saw; rsisink's cycle-log (where rsisink has one) says in which
#   cycles a limit acted.
# Then a summary table and a PNG plot (matplotlib).
#
#   bash scripts/virtual-cell-demo.sh            # results in /tmp/sensorguide-demo
#   OUT=/some/dir bash scripts/virtual-cell-demo.sh
#   DEMO_VARS="FILTER_OPTIONS='damping=60'" bash scripts/virtual-cell-demo.sh   # more pipeline
#                                       # variables (pipelines/virtual-cell.pipeline) for sg-run
#   LINK_RATE=off bash scripts/virtual-cell-demo.sh   # the cameras' links at memory speed
#                                       # (default 1gbit: each shaped as 1 GbE, fake-rig
#                                       # --link-rate: a full frame takes ~19 ms, as in a cell)
#   RIG_OPTIONS="--prefix mine" bash scripts/virtual-cell-demo.sh   # more fake-rig options
#
# Needs root for the network namespaces. Without root it falls back to Aravis's in-process Fake
# interface (sg-run --fake-rig; the same scene, cameras inside the pipeline process) and says so.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD=${BUILD:-$ROOT/build}
OUT=${OUT:-/tmp/sensorguide-demo}
LINK_RATE_GIVEN=${LINK_RATE:+yes}
LINK_RATE=${LINK_RATE:-1gbit}
RIG_OPTIONS=${RIG_OPTIONS:-}
. scripts/lib/demo.sh  # the scene (TRAJECTORY, ENGAGE_CHOICES, HIDE_AT), engage and waits
RUN_AFTER_ENGAGE=17  # the run ends 17 s after engage
demo_build
rm -rf "$OUT"
mkdir -p "$OUT"
# rsisink's per-cycle log of the limits, if this rsisink has it.
RSI_OPTIONS=
# (Not `gst-inspect | grep -q`: grep quits at the first match, gst-inspect dies of SIGPIPE, and
# pipefail makes the test false.)
if gst-inspect-1.0 rsisink 2>/dev/null | grep -c 'cycle-log' >/dev/null; then
  RSI_OPTIONS="cycle-log=$OUT/cycles.csv"
fi
demo_cpus
RSI_OPTIONS="$RSI_OPTIONS $RSI_CPU"

# Inside the client namespace: the pipeline first (rsisink answers from READY on), then the
# controller once rsisink's port is bound and the sensor runs, engaged at ENGAGE_AT.
cat > "$OUT/cell.sh" <<INNER
set -u
cd "$ROOT"
. scripts/lib/demo.sh
"$BUILD/tools/sg-run/sg-run" \$SG_RIG --stats "$OUT/stats.txt" --latency "$OUT/latency.csv" \\
    --duration 60 \\
    pipelines/virtual-cell.pipeline OUT="$OUT" RSI_OPTIONS="$RSI_OPTIONS" \$SG_VARS ${DEMO_VARS:-} \\
    > "$OUT/sg-run.log" 2>&1 &
SG=\$!
wait_for_udp_port 49152 \$SG  # bound by rsisink
# The controller starts RSI once the sensor runs (sg-run's first status line), as in a cell.
wait_for_line "$OUT/sg-run.log" '] cam' \$SG
if ! e=\$(engage_cycle "$OUT/truth.csv" "$ENGAGE_LIST" 500 2>"$OUT/krc4-sim.log"); then
  echo 1 > "$OUT/krc4-sim.rc"
else
  read -r engage engage_at now_ms <<<"\$e"
  seconds=\$(( (engage * 4 + $RUN_AFTER_ENGAGE * 1000 + 999) / 1000 ))
  echo "engaged at trajectory time \$engage_at s (krc4-sim cycle \$engage; it started at trajectory time \$now_ms ms)" > "$OUT/engage.txt"
  kill -0 \$SG 2>/dev/null &&
  "$BUILD/tools/krc4-sim/krc4-sim" --config rsi/sensorguide.xml --seconds \$seconds \\
      --engage-at-cycle \$engage --csv "$OUT/robot.csv" --summary "$OUT/robot.txt" $KRC4_CPU \\
      > "$OUT/krc4-sim.log" 2>&1
  echo \$? > "$OUT/krc4-sim.rc"
fi
kill -INT \$SG 2>/dev/null  # the run is over: sg-run ends with EOS (else at --duration)
wait \$SG
echo \$? > "$OUT/sg-run.rc"
INNER

echo "virtual cell demo: figure-eight, engage at trajectory time ${ENGAGE_CHOICES// / or } s, marker hidden at ${HIDE_AT} s for 1 s, ${RUN_AFTER_ENGAGE} s engaged; files in $OUT"
[ "$(id -u)" != 0 ] || echo "camera links: $LINK_RATE (LINK_RATE=off: memory speed; frame arrival after exposure below)"
if [ "$(id -u)" = 0 ]; then
  "$BUILD/tools/fake-rig/fake-rig" $RIG_CPU --quiet --truth "$OUT/truth.csv" --hide "$HIDE_AT:1" \
      --trajectory "$TRAJECTORY" --link-rate "$LINK_RATE" $RIG_OPTIONS \
      -- env SG_RIG= SG_VARS= bash "$OUT/cell.sh" 2> "$OUT/fake-rig.log"
else
  echo "not root: no network namespaces; using the in-process Aravis Fake interface instead"
  [ -z "$LINK_RATE_GIVEN" ] || [ "$LINK_RATE" = off ] ||
    echo "LINK_RATE=$LINK_RATE ignored: the in-process cameras have no link"
  SG_RIG="--fake-rig --rig-truth $OUT/truth.csv --rig-hide $HIDE_AT:1 --rig-trajectory $TRAJECTORY" \
  SG_VARS="CAMERA_LEFT=Fake_1 CAMERA_RIGHT=Fake_1 RSI_PORT=49152" bash "$OUT/cell.sh"
fi

echo
tail -n 1 "$OUT/sg-run.log" || true
[ -s "$OUT/fake-rig.log" ] && { grep -h '^fake-rig: link ' "$OUT/fake-rig.log" || true; tail -n 1 "$OUT/fake-rig.log"; }
demo_report
echo "plot: $OUT/demo.png"
rc=0
[ "$(cat "$OUT/krc4-sim.rc")" = 0 ] || { echo "krc4-sim ended with status $(cat "$OUT/krc4-sim.rc"): $(tail -n 1 "$OUT/krc4-sim.log")"; rc=1; }
[ "$(cat "$OUT/sg-run.rc")" = 0 ] || { echo "sg-run ended with status $(cat "$OUT/sg-run.rc")"; rc=1; }
exit $rc
