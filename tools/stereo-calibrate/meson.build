stereo_calibrate = executable('stereo-calibrate', 'main.cpp',
  include_directories: config_inc,
  dependencies: [core_dep, gst_dep, gstvideo_dep, gstapp_dep],
  install: true)
