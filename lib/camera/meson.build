# camera timing: a frame's exposure instant on the host clock from the camera's own timestamp
area_sources = files('exposure_clock.cpp')
area_external = []
