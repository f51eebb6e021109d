# Benchmarks print figures; they never pass or fail on time. Run them with scripts/bench.sh.
bench_targets = []
# Each area's folder registers its programs with benchmark(..., env: test_env): `meson test
# --benchmark` runs them one at a time; plain `meson test` (the suite) never does.
subdir('rsi')
subdir('fuzz')
subdir('geometry')
subdir('vision')
subdir('filter')
subdir('render')
subdir('tracking')
subdir('cell')
subdir('remote')
subdir('record')
subdir('loop')
subdir('mutants')
