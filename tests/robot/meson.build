# lib/robot's pure C++ core (motion generation) and the closed loop in simulated time
# (lib/rsi/loop_sim.h); the element and the guidance model are in tests/rsisink.
foreach t : ['test_motion', 'test_loop_sim']
  extra = t == 'test_loop_sim' ? ['loop_sim_trajectory.cpp'] : []
  exe = executable(t, [t + '.cpp'] + extra, include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'robot', timeout: 120)
endforeach
