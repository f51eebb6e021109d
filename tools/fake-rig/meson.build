# fake-rig: two Aravis fake GigE Vision cameras in network namespaces (needs aravis); the scene
# they draw is lib/render/rig_scene.h; --link-rate shapes their links (link_shaping.h, also
# used by test_fake_rig to read the links' counters).
if aravis_dep.found()
  fake_rig_link_lib = static_library('fake-rig-link', 'link_shaping.cpp')
  fake_rig_link_dep = declare_dependency(link_with: fake_rig_link_lib,
    include_directories: include_directories('.'))
  executable('fake-rig', 'fake-rig.cpp',
    dependencies: [core_dep, aravis_dep, threads_dep, fake_rig_link_dep],
    install: true)
endif
