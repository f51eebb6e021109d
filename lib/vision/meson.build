# marker detection, sub-pixel corners, stereo pairing rules, the preview drawing
area_sources = files('edge_corners.cpp', 'marker_detector.cpp', 'stereo_detector.cpp',
  'stereo_pairing.cpp', 'preview.cpp')
area_external = [opencv_dep, eigen_dep, threads_dep]
