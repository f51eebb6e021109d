# Element tests (GStreamer's convention: tests/elements/test_<element>.c[pp]) and the test that
# holds every element's documentation to its behaviour.
sg_plugins = [gstarucostereo, gstposefilter, gstrsisink, gstvirtualrig, gststereopreview]
exe = executable('test_element_docs', 'test_element_docs.cpp', include_directories: test_inc,
  dependencies: test_deps)
test('test_element_docs', exe, env: test_env, suite: 'elements', timeout: 120,
  depends: sg_plugins)
