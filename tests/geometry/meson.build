foreach t : ['test_calibration', 'test_body', 'test_camera_model',
    'test_triangulation', 'test_pose_estimation']
  exe = executable(t, t + '.cpp', include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'geometry', timeout: 60)
endforeach
