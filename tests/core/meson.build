foreach t : ['test_wire', 'test_kuka_rotation', 'test_pose_csv', 'test_observation_csv',
          'test_latency_log']
  exe = executable(t, t + '.cpp', include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'core', timeout: 60)
endforeach
