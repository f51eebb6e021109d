#!/usr/bin/env bash
# Real photographs of ArUco markers for the detection tests: the OpenCV tutorial's photos that
# Debian ships in opencv-doc (4.6.0, the same release as libopencv-dev). Only the .deb is
# downloaded (apt-get download, ~96 MB, no install: many images exclude /usr/share/doc) and the
# few photos are extracted. Idempotent; prints the folder last. SG_PHOTO_DIR overrides it.
set -euo pipefail
dir=${SG_PHOTO_DIR:-/var/cache/sensorguide/opencv-doc}
photos=(singlemarkersoriginal.jpg singlemarkersrejected.jpg singlemarkersdetection.jpg
  singlemarkerssource.png charucoboard.jpg)
have=1
for p in "${photos[@]}"; do [ -s "$dir/$p" ] || have=0; done
if [ $have = 1 ]; then
  echo "$dir"
  exit 0
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$dir"
(cd "$work" && apt-get download opencv-doc >"$work/apt.log" 2>&1) || {
  # Stale or absent package lists: refresh once (as the bootstrap does), then retry.
  if [ "$(id -u)" -eq 0 ]; then apt-get update >>"$work/apt.log" 2>&1 || true; fi
  (cd "$work" && apt-get download opencv-doc >>"$work/apt.log" 2>&1) || {
    echo "fetch-photos: cannot download opencv-doc (apt-get download); the real-photo" \
      "detection test needs it:" >&2
    tail -5 "$work/apt.log" >&2
    exit 1
  }
}
deb=$(ls "$work"/opencv-doc_*.deb)
members=()
for p in "${photos[@]}"; do members+=("./usr/share/doc/opencv-doc/opencv4/html/$p"); done
dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$work" "${members[@]}"
for p in "${photos[@]}"; do cp "$work/usr/share/doc/opencv-doc/opencv4/html/$p" "$dir/$p"; done
echo "fetch-photos: $(basename "$deb"): ${#photos[@]} photos in $dir" >&2
echo "$dir"
