foreach t : ['test_filter', 'test_filter_vs_seed']
  exe = executable(t, t + '.cpp', include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'filter', timeout: 120)
endforeach
