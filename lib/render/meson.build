# the synthetic stereo scene: trajectories, the renderer, the rig model (what a camera of the
# virtual rig shows, rig_model.h), one virtual rig camera (virtualrigsrc), the fake GigE rig's
# two-camera scene and its frame stamp (fake-rig, sg-run, tests/cell), the cell's picture of the
# robot's tool with its time code (cellviewsrc, timecodelatency)
area_sources = files('trajectory.cpp', 'renderer.cpp', 'rig_model.cpp', 'virtual_rig.cpp',
  'rig_scene.cpp', 'cell_view.cpp')
area_external = [opencv_dep, eigen_dep, threads_dep]
