# The pure C++ core: no GStreamer types. One static library per area (its folder), each built and
# linked against only the areas below it in `lib_layers`, so the layering is the build's:
# - every area is linked whole into a small check program with only those areas, so a call into
#   any other area is an undefined symbol, a build error;
# - tests/core/test_layering checks every #include of an area against the same table.
lib_inc = include_directories('.')
lib_layers = {  # area: the areas it may use directly (and through them, theirs)
  'core': [],                        # wire formats, KUKA rotations, errors, UDP receive
  'geometry': ['core'],              # calibration, camera model, triangulation, bodies, boards
  'vision': ['geometry'],            # marker detection and sub-pixel corners
  'render': ['geometry'],            # synthetic stereo scene (virtual rig)
  'filter': ['core'],                # pose filters (the seed's baseline and the error-state IMM)
  'rsi': ['core'],                   # RSI configuration, telegram codec, the KRC4 emulator core
  'robot': ['geometry', 'rsi'],      # registration, guidance, motion, the RSI answerer
  'calib': ['geometry'],             # stereo calibration, camera-to-robot registration solver
  'loop': ['filter', 'robot'],       # the closed loop in simulated time
  'link': ['core'],                  # the remote link: key file, pose RTP payload, WAN profiles
  'camera': ['core'],                # camera timing: exposure instants from camera timestamps
}
lib_deps = {}
lib_all = []
lib_link_check = files('link_check.cpp')
foreach area : ['core', 'geometry', 'vision', 'render', 'filter', 'rsi', 'robot', 'calib', 'loop',
    'link', 'camera']
  subdir(area)  # sets area_sources and area_external (the outside libraries it uses)
  uses = []
  foreach below : lib_layers[area]
    uses += lib_deps[below]
  endforeach
  area_lib = static_library('sg-' + area, area_sources,
    include_directories: [lib_inc, config_inc],
    dependencies: uses + area_external,
    pic: true)
  lib_deps += {area: declare_dependency(link_with: area_lib, include_directories: lib_inc,
    dependencies: uses + area_external)}
  lib_all += lib_deps[area]
  executable('link-check-' + area, lib_link_check, link_whole: area_lib,
    dependencies: uses + area_external)
endforeach

# Everything, for the plugins, tools and tests that use several areas.
core_dep = declare_dependency(dependencies: lib_all)
