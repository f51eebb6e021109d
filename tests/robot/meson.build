# lib/robot's pure C++ core: guidance and its safety property, motion generation, the answerer's
# allocation-free thread, and the closed loop in simulated time (lib/loop/loop_sim.h).
foreach t : ['test_guidance', 'test_motion', 'test_loop_sim']
  extra = t == 'test_loop_sim' ? ['loop_sim_trajectory.cpp'] : []
  exe = executable(t, [t + '.cpp'] + extra, include_directories: test_inc, dependencies: test_deps)
  test(t, exe, env: test_env, suite: 'robot', timeout: 120)
endforeach

# The answering thread: no allocation after warm-up (malloc interposed), late answers by cause,
# the cycle sink (sg-register listen: RIst of every answered telegram, zero corrections).
# Not parallel: one case holds a CPU with a SCHED_FIFO hog for a few 12 ms bursts.
exe = executable('test_answer_alloc', 'test_answer_alloc.cpp', include_directories: test_inc,
  dependencies: test_deps + [threads_dep])
test('test_answer_alloc', exe, env: test_env, suite: 'robot', timeout: 120, is_parallel: false)
