# One test per element, GStreamer's convention (tests/elements/test_<element>.cpp), and the test
# that holds every element's documentation to its behaviour. Each loads build/plugins through
# GST_PLUGIN_PATH, so the plugins it uses are built first (depends).
sg_plugins = [gstarucostereo, gstposefilter, gstrsisink, gstvirtualrig, gststereopreview,
  gstposelink]
element_tests = {
  'test_arucostereo': [[], [gstarucostereo]],
  'test_stereotriangulate': [[], [gstarucostereo]],
  'test_posefilter': [[sg_gst_common_dep], [gstposefilter]],
  'test_posesink': [[sg_gst_common_dep], [gstposefilter]],
  'test_rsisink': [[sg_gst_common_dep], [gstrsisink]],
  'test_virtualrigsrc': [[gstvideo_dep], [gstvirtualrig]],
  'test_stereopreview': [[gstapp_dep, gstvideo_dep, sg_run_file_dep],
                         [gststereopreview, gstarucostereo, gstvirtualrig]],
  'test_rtpposepay': [[gstrtp_dep], [gstposelink]],
  'test_rtpposedepay': [[gstrtp_dep, sg_gst_common_dep], [gstposelink]],
  'test_poselinksrc': [[gstapp_dep, threads_dep], [gstposelink]],
  'test_poselinksink': [[gstapp_dep, threads_dep], [gstposelink]],
  'test_cellviewsrc': [[gstapp_dep], [gstvirtualrig, gstrsisink]],
  'test_timecodelatency': [[], [gstposelink]],
  'test_element_docs': [[], sg_plugins],
}
if aravis_dep.found()
  sg_plugins += gstgigecam
  element_tests += {'test_gigecamsrc': [[gstapp_dep, aravis_dep], [gstgigecam]],
                    'test_element_docs': [[], sg_plugins]}
endif
foreach t, spec : element_tests
  exe = executable(t, t + '.cpp',
    include_directories: [test_inc, include_directories('../../tools/sg-run')],
    dependencies: test_deps + spec[0])
  test(t, exe, env: test_env, suite: 'elements', timeout: 120, depends: spec[1])
endforeach
