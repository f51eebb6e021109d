# RSI configuration XML (pugixml) and the Rob/Sen telegram codec (bounded scanner, no DOM).
rsi_sources = files(
  'rsi_config.cpp',
  'telegram.cpp',
)
area_sources = rsi_sources
area_sources += files('krc4_sim.cpp', 'robot_model.cpp')  # the KRC4 emulator core (tools/krc4-sim)
area_external = [pugixml_dep, eigen_dep, threads_dep]
