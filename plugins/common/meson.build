sg_gst_common_lib = static_library('sg-gst-common', 'sgerror.cpp', 'sglinkevent.cpp',
  'sgposequery.cpp', 'sgstereoinput.cpp',
  dependencies: [gst_dep, gstbase_dep, gstvideo_dep, core_dep],
  pic: true)
sg_gst_common_dep = declare_dependency(link_with: sg_gst_common_lib,
  include_directories: include_directories('.'),
  dependencies: [gst_dep, gstbase_dep, gstvideo_dep, core_dep])
