# virtualrigsrc: one camera of the virtual calibrated rig; cellviewsrc: the virtual cell's picture
# of the robot's tool (logic in lib/render).
gstvirtualrig = library('gstvirtualrig',
  'plugin.cpp', 'gstvirtualrigsrc.cpp', 'gstcellviewsrc.cpp',
  dependencies: [gst_dep, gstbase_dep, gstvideo_dep, sg_gst_common_dep, core_dep],
  cpp_args: plugin_cpp_args,
  include_directories: config_inc,
  install: true,
  install_dir: plugins_install_dir)
