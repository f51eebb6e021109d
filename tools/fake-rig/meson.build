# fake-rig: two Aravis fake GigE Vision cameras in network namespaces (needs aravis); the scene
# they draw is lib/render/rig_scene.h.
if aravis_dep.found()
  executable('fake-rig', 'fake-rig.cpp', dependencies: [core_dep, aravis_dep, threads_dep],
    install: true)
endif
