# The virtual cell end to end (issue 5): fake GigE rig, sg-run, pipelines.
if aravis_dep.found()
  test_fake_rig = executable('test_fake_rig', 'test_fake_rig.cpp',
    include_directories: test_inc,
    dependencies: test_deps + [gstapp_dep, fake_rig_link_dep])
  test('test_fake_rig', test_fake_rig, env: test_env, suite: 'cell', timeout: 120,
    is_parallel: false)
endif
test_sg_run = executable('test_sg_run', 'test_sg_run.cpp', include_directories: test_inc,
  dependencies: test_deps + [gstapp_dep, sg_run_file_dep])
test('test_sg_run', test_sg_run, env: test_env, suite: 'cell', timeout: 120, depends: sg_run)
exe = executable('test_sg_run_options', 'test_sg_run_options.cpp', include_directories: test_inc,
  dependencies: test_deps + [sg_run_file_dep])
test('test_sg_run_options', exe, env: test_env, suite: 'cell', timeout: 60)
exe = executable('test_sg_run_parts', 'test_sg_run_parts.cpp', include_directories: test_inc,
  dependencies: test_deps + [sg_run_parts_dep, opencv_dep])
test('test_sg_run_parts', exe, env: test_env, suite: 'cell', timeout: 180)
exe = executable('test_sg_run_status', 'test_sg_run_status.cpp', include_directories: test_inc,
  dependencies: test_deps + [sg_run_status_dep])
test('test_sg_run_status', exe, env: test_env, suite: 'cell', timeout: 60)
if aravis_dep.found()
  test_closed_loop = executable('test_closed_loop', 'test_closed_loop.cpp',
    include_directories: test_inc,
    dependencies: test_deps + [gstapp_dep, cell_report_dep])
  # Not parallel: it shares the two cores with the rig it starts; the cameras need them.
  test('test_closed_loop', test_closed_loop, env: test_env, suite: 'cell', timeout: 900,
    is_parallel: false)
  # scripts/remote-demo.sh (three namespaces, the fake rig, wan): not parallel either.
  test_remote = executable('test_remote', 'test_remote.cpp', include_directories: test_inc,
    dependencies: test_deps + [cell_report_dep])
  test('test_remote', test_remote, env: test_env, suite: 'cell', timeout: 400,
    is_parallel: false)
endif
test_latency_report = executable('test_latency_report', 'test_latency_report.cpp',
  include_directories: test_inc, dependencies: test_deps + [cell_report_dep])
test('test_latency_report', test_latency_report, env: test_env, suite: 'cell', timeout: 60)
test_cell_report = executable('test_cell_report', 'test_cell_report.cpp',
  include_directories: test_inc, dependencies: test_deps + [cell_report_dep])
test('test_cell_report', test_cell_report, env: test_env, suite: 'cell', timeout: 60)
# krc4-sim's emulator against rsisink over loopback UDP (real time: ~16 s).
exe = executable('test_krc4_loop', 'test_krc4_loop.cpp', include_directories: test_inc,
  dependencies: test_deps + [robot_demo_dep])
test('test_krc4_loop', exe, env: test_env, suite: 'cell', timeout: 120, depends: gstrsisink)
