# Stereo calibration (board option and detection, the calibration procedure) and camera-to-robot
# registration. The boards themselves are lib/geometry/board_spec.h.
area_sources = files('board.cpp', 'stereo_calibrator.cpp', 'registration_solver.cpp',
  'registration_log.cpp')
area_external = [opencv_dep, eigen_dep]
