# calibration and body I/O, camera model, triangulation, rigid fits, the tracker, boards
area_sources = files('calibration.cpp', 'body.cpp', 'yaml_io.cpp', 'board_spec.cpp')
area_sources += files('camera_model.cpp', 'triangulation.cpp', 'pose_estimation.cpp',
  'stereo_tracker.cpp', 'synthetic.cpp')
area_external = [opencv_dep, eigen_dep]
