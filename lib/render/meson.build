# the synthetic stereo scene (virtual rig): trajectories, the renderer, one rig camera
area_sources = files('trajectory.cpp', 'renderer.cpp', 'virtual_rig.cpp')
area_external = [opencv_dep, eigen_dep, threads_dep]
