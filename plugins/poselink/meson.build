# plugin 'poselink': rtpposepay / rtpposedepay (the pose stream's RTP payload, exposure on the
# shared clock), poselinksink / poselinksrc (the operator and gateway ends: SRTP, RTCP, clock, the
# cell's picture back) and timecodelatency (the picture's glass-to-glass latency).
gstposelink = library('gstposelink',
  'plugin.cpp', 'gstrtpposepay.cpp', 'gstrtpposedepay.cpp', 'gstposelinksink.cpp',
  'gstposelinksrc.cpp', 'gsttimecodelatency.cpp', 'sglinkparts.cpp',
  dependencies: [gst_dep, gstbase_dep, gstvideo_dep, gstrtp_dep, gstnet_dep, gio_dep, core_dep,
    sg_gst_common_dep],
  cpp_args: plugin_cpp_args,
  include_directories: config_inc,
  install: true,
  install_dir: plugins_install_dir)
