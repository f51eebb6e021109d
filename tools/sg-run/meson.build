# sg-run: the pipeline runner (pipelines/*.pipeline). With aravis it also offers --fake-rig.
# Its pure C++ parts (pipeline files, the command line) are a library the tests link.
sg_run_args = []
if aravis_dep.found()
  sg_run_args += '-DSG_HAVE_ARAVIS'
endif
sg_run_lib = static_library('sg-run-file', 'pipeline_file.cpp', 'run_options.cpp',
  cpp_args: sg_run_args)
sg_run_file_dep = declare_dependency(link_with: sg_run_lib,
  include_directories: include_directories('.'))
sg_run_deps = [gst_dep, gstvideo_dep, core_dep, sg_run_file_dep,
  sg_gst_common_dep]
if aravis_dep.found()
  sg_run_deps += aravis_dep
endif
# The status line and final figures (GStreamer structures in, text out).
sg_run_status_lib = static_library('sg-run-status', 'status_board.cpp',
  dependencies: [gst_dep, core_dep])
sg_run_status_dep = declare_dependency(link_with: sg_run_status_lib,
  include_directories: include_directories('.'), dependencies: [gst_dep, core_dep])
sg_run_deps += sg_run_status_dep
# The GStreamer parts: probes, detachable branches (recording, preview), the --preview
# snapshots and the in-process rig.
sg_run_parts_src = ['gst_walk.cpp', 'probes.cpp', 'branch.cpp', 'preview_branch.cpp']
if aravis_dep.found()
  sg_run_parts_src += 'in_process_rig.cpp'
endif
sg_run_parts_lib = static_library('sg-run-parts', sg_run_parts_src, cpp_args: sg_run_args,
  dependencies: sg_run_deps + [gstapp_dep])
sg_run_parts_dep = declare_dependency(link_with: sg_run_parts_lib,
  include_directories: include_directories('.'), dependencies: sg_run_deps + [gstapp_dep])
sg_run = executable('sg-run', 'sg-run.cpp', cpp_args: sg_run_args,
  dependencies: sg_run_parts_dep, install: true)
