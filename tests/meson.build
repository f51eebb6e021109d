# Every test is a Check program (gstcheck's Check, GST_CHECK_MAIN) run by `meson test --verbose`.
test_env = environment()
test_env.set('GST_PLUGIN_PATH', plugins_build_dir)
test_env.set('GST_REGISTRY', meson.current_build_dir() / 'registry.bin')
test_env.set('SG_SOURCE_ROOT', meson.project_source_root())
test_env.set('SG_BUILD_ROOT', meson.project_build_root())
test_env.set('CK_DEFAULT_TIMEOUT', '120')
test_env.set('GST_DEBUG', '*:1')

test_inc = include_directories('common')
test_deps = [gstcheck_dep, gst_dep, core_dep]

subdir('core')
subdir('geometry')
subdir('rsi')
subdir('robot')
subdir('fuzz')  # libFuzzer targets of every parser of outside input
subdir('filter')
subdir('cell')
subdir('calib')
subdir('vision')
subdir('render')
subdir('tracking')
subdir('reliability')
subdir('replay')
subdir('elements')
subdir('link')      # the remote link: lib/link and the poselink elements
subdir('camera')    # camera timing: lib/camera
subdir('layering')  # lib/'s areas use only the areas below them
