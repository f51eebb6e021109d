# The closed loop (posefilter -> rsisink <-> krc4-sim) at three speeds, the project's motion
# generation against the seed's approach in the same run: bash scripts/bench.sh loop
bench_loop = executable('bench_loop', 'bench_loop.cpp',
  dependencies: [core_dep, gst_dep, cell_report_dep])
benchmark('loop', bench_loop, env: test_env, timeout: 0, depends: [gstrsisink, gstposefilter])
bench_targets += bench_loop
# A run's recorded poses through filter, rsisink's cycle and the robot model in simulated time,
# settings side by side (not a benchmark of its own: a tool for tuning on real dropouts).
loop_replay = executable('loop_replay', 'loop_replay.cpp',
  dependencies: [core_dep, cell_report_dep])
bench_targets += loop_replay
