bench_vision = executable('bench_vision', 'bench_vision.cpp',
  include_directories: include_directories('../../tests/common'),
  dependencies: [core_dep])
bench_targets += bench_vision
benchmark('vision', bench_vision, env: test_env, timeout: 0)
