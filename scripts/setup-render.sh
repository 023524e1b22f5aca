#!/usr/bin/env bash
# Installs what `tacl render` needs and cargo does not fetch: Mesa's EGL (a
# software renderer where there is no GPU) and ffmpeg, from Debian's packages.
# Without root, ask for `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri
# ffmpeg`; nothing but `tacl render` and its tests needs them.
exec "$(dirname "$0")/apt-ensure.sh" "tacl render" 0 libegl1 libegl-mesa0 libgl1-mesa-dri ffmpeg
