# Sourced by the demos (virtual-cell-demo.sh, remote-demo.sh): where the real-time parts run,
# and, inside the namespace where krc4-sim starts, when to engage the robot so that every run
# engages at the same instant of the rig's trajectory, whenever the pipeline happened to come up.

# The scene both demos show. Trajectory time (s): the figure-eight (period 7 s) crosses its
# centre at 3.5 + 7 k s. The robot engages at the first of 10.5 s and 17.5 s that leaves krc4-sim
# 2 s (a loaded host brings the pipeline up late); the hide is 9.1 or 2.1 s later, the same phase
# either way, so the hand's path keeps >= 67 mm of margin in the box before and after the
# re-anchor. rot=15: the hand turns up to ~23 deg from its engage orientation, inside rsisink's
# 30 deg rotation cone with margin (at rot=20 it reached 30.6 deg and the cone cut the rotation
# in 19 % of the engaged cycles). ENGAGE_LIST: "AT_NS:LABEL ..." for engage_cycle.
TRAJECTORY=figure8:period=7,ax=120,ay=70,az=30,rot=15
ENGAGE_CHOICES="10.5 17.5"
HIDE_AT=19.6
to_ns() { awk -v s="$1" 'BEGIN { printf "%.0f", s * 1e9 }'; }
ENGAGE_LIST=$(for e in $ENGAGE_CHOICES; do printf '%s:%s ' "$(to_ns "$e")" "$e"; done)

# demo_build: builds the tools if they are missing (into BUILD) and points GStreamer at the
# plugins, with a registry of the demos' own.
demo_build() {
  if [ ! -x "$BUILD/tools/sg-run/sg-run" ] || [ ! -x "$BUILD/tools/krc4-sim/krc4-sim" ]; then
    [ -d "$BUILD" ] || meson setup "$BUILD"
    ninja -C "$BUILD" -j2
  fi
  export GST_PLUGIN_PATH=$BUILD/plugins
  export GST_REGISTRY=$BUILD/demo-registry.bin
}

# demo_report [CELL-REPORT OPTION...]: after a run into OUT, the engage line, krc4-sim's summary
# and cell-report's (its plot in OUT/demo.png), from OUT's files; cell-report's exit status.
demo_report() {
  cat "$OUT/engage.txt" 2>/dev/null || true
  sed -n '/^krc4-sim:/,$p' "$OUT/krc4-sim.log" || true
  echo
  local cycle_log=()
  [ -s "$OUT/cycles.csv" ] && cycle_log=(--cycle-log "$OUT/cycles.csv")
  "$BUILD/tools/cell-report/cell-report" --truth "$OUT/truth.csv" --poses "$OUT/poses.csv" \
      --robot "$OUT/robot.csv" --stats "$OUT/stats.txt" --latency "$OUT/latency.csv" \
      "${cycle_log[@]}" --registration data/virtual-cell/registration.yml --png "$OUT/demo.png" "$@"
}

# stats_value FILE KEY: KEY's value (KEY a sed pattern) in an sg-run --stats file; nothing when
# the file or the key is missing.
stats_value() { if [ -f "$1" ]; then sed -n "s/^$2=//p" "$1" | head -n 1; fi; }

# demo_cpus: sets RSI_CPU (rsisink's option), KRC4_CPU and RIG_CPU (krc4-sim's and fake-rig's):
# the RSI exchange (rsisink's answering thread, krc4-sim) on CPU 0, the fake cameras' sending
# threads on the last CPU. Their ~230 MB/s through the veths is processed in softirqs that no
# real-time thread can preempt (measured here: 100 late answers and an RSI stop in 11 s with
# everything on any CPU, 0-7 late in 17 s apart). Empty on a single CPU.
demo_cpus() {
  RSI_CPU= KRC4_CPU= RIG_CPU=
  if [ "$(nproc)" -ge 2 ]; then
    RSI_CPU="cpu-affinity=0"
    KRC4_CPU="--cpu 0"
    RIG_CPU="--cpu $(( $(nproc) - 1 ))"
  fi
}

#   engage_cycle TRUTH_CSV "AT_NS:LABEL ..." MIN_CYCLES
# prints "CYCLE LABEL NOW_MS": the krc4-sim cycle (4 ms) of the first choice at least MIN_CYCLES
# away, its label (trajectory time, s) and the trajectory time now (ms); or says why not on
# stderr and returns 1. The trajectory clock: the first ground-truth row's exposure (t_ns,
# CLOCK_REALTIME) minus its trajectory time (t_traj_ns, column 14).
engage_cycle() {
  local truth=$1 choices=$2 min=$3 row epoch now at c
  IFS=, read -ra row < <(sed -n 2p "$truth")
  if [ ${#row[@]} -lt 14 ]; then
    echo "no ground truth yet in $truth: the cameras did not start" >&2
    return 1
  fi
  epoch=$(( row[0] - row[13] ))
  now=$(( $(date +%s%N) - epoch ))
  for at in $choices; do
    c=$(( (${at%%:*} - now) / 4000000 ))
    if [ $c -ge "$min" ]; then
      echo "$c ${at#*:} $(( now / 1000000 ))"
      return 0
    fi
  done
  echo "the pipeline came up too late (trajectory time $(( now / 1000000 )) ms; engage choices: $choices)" >&2
  return 1
}

# wait_for_udp_port PORT [PID]: until this namespace has a UDP socket bound to PORT (up to 10 s,
# or until process PID ends).
wait_for_udp_port() {
  local hex i
  hex=$(printf ':%04X ' "$1")
  for i in $(seq 200); do
    grep -q "$hex" /proc/net/udp && return 0
    [ -n "${2:-}" ] && ! kill -0 "$2" 2>/dev/null && return 1
    sleep 0.05
  done
  return 1
}

# wait_for_line FILE TEXT [PID]: until FILE has a line with TEXT (up to 10 s, or until PID ends).
wait_for_line() {
  local i
  for i in $(seq 200); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    [ -n "${3:-}" ] && ! kill -0 "$3" 2>/dev/null && return 1
    sleep 0.05
  done
  return 1
}
