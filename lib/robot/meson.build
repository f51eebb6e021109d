# camera-to-base registration, guidance (correction model, motion generation, safety limiter),
# the RSI answerer and its thread
area_sources = files(
  'answerer.cpp',
  'controller_hold.cpp',
  'guidance.cpp',
  'motion.cpp',
  'registration.cpp',
)
area_external = [opencv_dep, eigen_dep, threads_dep]
