# lib/'s layering as a test: the includes of each area against lib_layers (lib/meson.build).
lib_layers_text = []
foreach area, uses : lib_layers
  lib_layers_text += area + '=' + ','.join(uses)
endforeach
exe = executable('test_layering', 'test_layering.cpp', include_directories: test_inc,
  dependencies: [gstcheck_dep, gst_dep])
test('test_layering', exe, suite: 'layering', timeout: 60,
  env: {'SG_SOURCE_ROOT': meson.project_source_root(), 'SG_LIB_LAYERS': ';'.join(lib_layers_text),
        'CK_DEFAULT_TIMEOUT': '60'})
