# plugin 'gigecam': gigecamsrc, a GigE Vision camera through Aravis whose PTS is the exposure
# (logic of the clock mapping in lib/camera). Built only where aravis-0.8 is found.
if aravis_dep.found()
  gstgigecam = library('gstgigecam',
    'plugin.cpp', 'gstgigecamsrc.cpp',
    dependencies: [gst_dep, gstbase_dep, gstvideo_dep, aravis_dep, core_dep, sg_gst_common_dep],
    cpp_args: plugin_cpp_args,
    include_directories: config_inc,
    install: true,
    install_dir: plugins_install_dir)
endif
