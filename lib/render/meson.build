# the synthetic stereo scene: trajectories, the renderer, one virtual rig camera (virtualrigsrc),
# the fake GigE rig's two-camera scene and its frame stamp (fake-rig, sg-run, tests/cell)
area_sources = files('trajectory.cpp', 'renderer.cpp', 'virtual_rig.cpp', 'rig_scene.cpp')
area_external = [opencv_dep, eigen_dep, threads_dep]
