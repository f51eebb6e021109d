# pose filters (the seed's baseline and the error-state IMM), the frame clock, the pose log
area_sources = files('eskf.cpp', 'frame_clock.cpp', 'pose_filter.cpp', 'pose_log.cpp',
  'seed_filter.cpp')
area_external = [eigen_dep]
