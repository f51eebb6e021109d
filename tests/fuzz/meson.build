# libFuzzer targets for every parser of outside input (clang++ -fsanitize=fuzzer,address,undefined),
# each built from the lib/ sources it fuzzes. The suite runs each for a few seconds
# (run_fuzz.sh); bench/fuzz runs each for 10 M executions. scripts/test.sh fails when a target
# the `fuzzer` option should have built is missing from the suite.
fuzz_opt = get_option('fuzzer')
fuzz_runner = find_program('run_fuzz.sh')
fuzz_targets = {}  # name -> [executable, seeds folder, dictionary ('' = none)]
fuzz_root = meson.project_source_root()
if not fuzz_opt.disabled()
  fuzz_clang = find_program('clang++-14', 'clang++', required: fuzz_opt)
  fuzz_flags = ['-std=c++17', '-O1', '-g', '-fsanitize=fuzzer,address,undefined',
                '-fno-sanitize-recover=undefined']
  fuzz_ok = false
  if fuzz_clang.found()
    # libFuzzer's runtime (libclang-rt-14-dev) may be missing even when clang is there.
    fuzz_probe = run_command(fuzz_clang, fuzz_flags, '-x', 'c++', '-o', '/dev/null',
      files('fuzz_probe.cpp'), check: false)
    fuzz_ok = fuzz_probe.returncode() == 0
    if not fuzz_ok and fuzz_opt.enabled()
      error('clang cannot link -fsanitize=fuzzer (install libclang-rt-14-dev): ' + fuzz_probe.stderr())
    endif
  endif
  if fuzz_ok
    fuzz_inc = ['-I' + fuzz_root / 'lib', '-I' + meson.current_source_dir(),
                '-isystem', opencv_dep.get_variable(pkgconfig: 'includedir'),
                '-isystem', eigen_dep.get_variable(pkgconfig: 'prefix') / 'include/eigen3']
    fuzz_headers = files('fuzz_check.h', '../../lib/rsi/rsi_config.h', '../../lib/rsi/telegram.h',
      '../../lib/geometry/calibration.h', '../../lib/geometry/body.h',
      '../../lib/geometry/yaml_io.h', '../../lib/robot/registration.h',
      '../../lib/core/kuka_rotation.h', '../../lib/core/wire.h', '../../lib/link/pose_rtp.h',
      '../../tools/sg-run/pipeline_file.h')
    # name: [sources (besides fuzz_NAME.cpp), libraries, seeds folder, dictionary]
    fuzz_specs = {
      'telegram': [rsi_sources, ['-lpugixml'], fuzz_root / 'tests/rsi/telegrams', 'telegram.dict'],
      'rsi_config': [rsi_sources, ['-lpugixml'], 'rsi_config', 'rsi_config.dict'],
      'yaml': [files('../../lib/geometry/calibration.cpp', '../../lib/geometry/body.cpp',
                     '../../lib/geometry/yaml_io.cpp', '../../lib/robot/registration.cpp',
                     '../../lib/core/kuka_rotation.cpp'),
               ['-lopencv_aruco', '-lopencv_core'], 'yaml', 'yaml.dict'],
      'wire': [files('../../lib/core/wire.cpp'), [], 'wire', ''],
      'pose_rtp': [files('../../lib/link/pose_rtp.cpp', '../../lib/core/wire.cpp'), [], 'pose_rtp',
                   ''],
      'pipeline_file': [files('../../tools/sg-run/pipeline_file.cpp'), [], 'pipeline_file',
                        'pipeline_file.dict'],
    }
    foreach name, spec : fuzz_specs
      exe = custom_target('fuzz_' + name,
        input: ['fuzz_' + name + '.cpp', spec[0]],
        output: 'fuzz_' + name,
        depend_files: fuzz_headers,
        command: [fuzz_clang, fuzz_flags, fuzz_inc, '-I' + fuzz_root / 'tools/sg-run',
                  '-DSG_RSI_CONFIG="' + fuzz_root / 'rsi/sensorguide.xml' + '"',
                  '@INPUT@', spec[1], '-o', '@OUTPUT@'],
        build_by_default: true)
      seeds = spec[2].startswith('/') ? spec[2] : meson.current_source_dir() / spec[2]
      dict = spec[3] == '' ? '-' : meson.current_source_dir() / spec[3]
      fuzz_targets += {name: [exe, seeds, dict]}
      # A few seconds each: the whole fuzz part of the suite stays near 30 s.
      test('fuzz_' + name, fuzz_runner, args: [exe.full_path(), seeds, dict, '6'],
        depends: exe, env: test_env, suite: 'fuzz', timeout: 120)
    endforeach
  endif
endif
