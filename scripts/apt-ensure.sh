#!/usr/bin/env bash
# Installs the Debian packages named after PURPOSE that are missing; what the
# setup scripts share. Idempotent; needs root (the machines here run as
# root). Without root it names the packages and exits with ON_NO_ROOT
# (0: a warning, 1: an error).
#   scripts/apt-ensure.sh PURPOSE ON_NO_ROOT PACKAGE...
set -euo pipefail
purpose=$1 on_no_root=$2
shift 2
missing=""
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" != 0 ]; then
  level=$([ "$on_no_root" = 0 ] && echo warning || echo error)
  echo "$level: $purpose needs:$missing (apt-get install$missing, as root)" >&2
  exit "$on_no_root"
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $missing >/dev/null
echo "installed:$missing"
