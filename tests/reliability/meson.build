# Bad input on every data pad: invalid poses and counters, never an element error; rsisink keeps
# answering and halts smoothly (real time: ~5 s).
exe = executable('test_garbage', 'test_garbage.cpp',
  include_directories: test_inc,
  dependencies: test_deps + [gstapp_dep, sg_gst_common_dep])
test('test_garbage', exe, env: test_env, suite: 'reliability', timeout: 180,
  depends: [gstarucostereo, gstposefilter, gstrsisink, gststereopreview])
