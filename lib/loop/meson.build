# The closed loop in simulated time (the filter, rsisink's cycle, krc4-sim's robot): loop_replay,
# tests/robot/test_loop_sim.
area_sources = files('loop_sim.cpp')
area_external = [eigen_dep]
