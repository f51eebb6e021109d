#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every test verbosely.
# Fails first, with the reason, when a test that this machine should have is not registered:
# meson drops the libFuzzer targets without clang/libFuzzer and the fake-rig tests without
# aravis, and a suite must never shrink silently. SG_TEST_ALLOW_MISSING="NAME ..." accepts
# named absences (said loudly).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$(bash "$root/scripts/build.sh")
expected=(
  "fuzz_telegram fuzz_rsi_config fuzz_yaml fuzz_wire fuzz_pose_rtp fuzz_pipeline_file|clang++-14 with libFuzzer (apt-get install clang-14 libclang-rt-14-dev)"
  "test_fake_rig test_closed_loop test_remote|aravis 0.8 (apt-get install libaravis-dev aravis-tools)"
)
listed=$(meson test -C "$build" --list 2>/dev/null)
fuzzer=$(meson introspect "$build" --buildoptions |
  python3 -c 'import json,sys; print([o["value"] for o in json.load(sys.stdin) if o["name"] == "fuzzer"][0])')
missing=0
for entry in "${expected[@]}"; do
  names=${entry%%|*} needs=${entry#*|}
  if [[ $names == fuzz_* && $fuzzer == disabled ]]; then
    echo "test.sh: WARNING: the fuzz tests are off (meson option fuzzer=disabled)" >&2
    continue
  fi
  for name in $names; do
    grep -qE "(^| / )$name\$" <<<"$listed" && continue
    if [[ " ${SG_TEST_ALLOW_MISSING:-} " == *" $name "* ]]; then
      echo "test.sh: WARNING: test $name is not registered (allowed by SG_TEST_ALLOW_MISSING)" >&2
      continue
    fi
    echo "test.sh: test $name is not registered: it needs $needs; meson skipped it" >&2
    missing=1
  done
done
[ $missing = 0 ] || {
  echo "test.sh: fix the above (see $build/meson-logs/meson-log.txt) or name the tests in" \
    "SG_TEST_ALLOW_MISSING" >&2
  exit 1
}
# The real photographs the detection tests check against OpenCV's standard detector.
SG_PHOTO_DIR=$(bash "$root/scripts/fetch-photos.sh")
export SG_PHOTO_DIR
# Two processes: CI has two cores; each test bounds its own time.
exec meson test -C "$build" --verbose --num-processes 2 --print-errorlogs "$@"
