foreach t : ['test_renderer', 'test_trajectory', 'test_rig_model', 'test_cell_view']
  exe = executable(t, t + '.cpp', include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'render', timeout: 120)
endforeach
