# The remote set-up (scripts/remote-demo.sh) per network profile, beside the one-host demo.
if aravis_dep.found()
  benchmark('remote', find_program('bash'), args: [files('bench-remote.sh')], env: test_env,
    timeout: 0)
endif
