#!/usr/bin/env bash
# Installs what `tacl render` needs and cargo does not fetch: Mesa's EGL (a
# software renderer where there is no GPU) and ffmpeg, from Debian's packages.
# Idempotent; needs root (the machines here run as root). Without root, ask
# for `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri ffmpeg`; nothing
# but `tacl render` and its tests needs them.
set -euo pipefail
PKGS="libegl1 libegl-mesa0 libgl1-mesa-dri ffmpeg"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "warning: tacl render needs:$missing (apt-get install$missing, as root)" >&2
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $missing >/dev/null
echo "installed:$missing"
