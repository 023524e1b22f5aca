#!/usr/bin/env bash
# Installs what the `mpi` feature (`mpirun -np R tacl train`) needs to build
# and run: OpenMPI and libclang (rsmpi generates its bindings with bindgen),
# from Debian's packages. Run by `make test` and `make build-mpi`; the
# default build needs none of it. Idempotent; needs root. Without root, ask
# for `apt-get install libopenmpi-dev openmpi-bin libclang-dev`.
set -euo pipefail
PKGS="libopenmpi-dev openmpi-bin libclang-dev"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "error: the mpi feature needs:$missing (apt-get install$missing, as root)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $missing >/dev/null
echo "installed:$missing"
