# robot-demo: scripted pose stream -> rsisink <-> KRC4 emulator, in one process. The library is
# shared with tests/cell/test_krc4_loop.cpp (emulator loop) and bench/rsi (answer time), so all run the same.
robot_demo_lib = static_library('robot-demo', 'robot_demo.cpp',
  dependencies: [gst_dep, core_dep],
  include_directories: config_inc)
robot_demo_dep = declare_dependency(link_with: robot_demo_lib,
  include_directories: include_directories('.'),
  dependencies: [gst_dep, core_dep])
robot_demo_exe = executable('robot-demo', 'robot-demo.cpp',
  dependencies: [robot_demo_dep],
  include_directories: config_inc,
  install: true)
