# RSI configuration XML (pugixml) and the Rob/Sen telegram codec (bounded scanner, no DOM).
rsi_sources = files(
  'rsi_config.cpp',
  'telegram.cpp',
)
core_sources += rsi_sources
core_sources += files('krc4_sim.cpp', 'robot_model.cpp')  # the KRC4 emulator core (tools/krc4-sim)
# The closed loop in simulated time (filter, rsisink's cycle, krc4-sim's robot): loop_replay, tests.
core_sources += files('loop_sim.cpp')
