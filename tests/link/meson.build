# lib/link: the key file, the pose RTP payload, the WAN profiles. The poselink elements have their
# own tests in tests/elements (test_rtpposepay, test_rtpposedepay, test_poselinksrc,
# test_poselinksink).
exe = executable('test_link', 'test_link.cpp', include_directories: test_inc,
  dependencies: test_deps)
test('test_link', exe, env: test_env, suite: 'link', timeout: 60)
