# lib/camera: exposure instants from camera timestamps. The gigecamsrc element has its own tests
# in tests/elements (test_gigecamsrc) and tests/cell (through the fake rig).
exe = executable('test_exposure_clock', 'test_exposure_clock.cpp', include_directories: test_inc,
  dependencies: test_deps)
test('test_exposure_clock', exe, env: test_env, suite: 'camera', timeout: 60)
