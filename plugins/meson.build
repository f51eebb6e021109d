# Every plugin's .so lands below this build folder; tests and scripts point GST_PLUGIN_PATH here.
plugins_build_dir = meson.current_build_dir()
subdir('common')
subdir('aruco-stereo')  # arucostereo, stereotriangulate
subdir('posefilter')    # posefilter, posesink
subdir('rsisink')       # rsisink
subdir('virtualrig')    # virtualrigsrc
subdir('preview')       # stereopreview
subdir('poselink')      # rtpposepay, rtpposedepay, poselinksink, poselinksrc
subdir('gigecam')       # gigecamsrc
