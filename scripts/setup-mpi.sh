#!/usr/bin/env bash
# Installs what the `mpi` feature (`mpirun -np R tacl train`) needs to build
# and run: OpenMPI and libclang (rsmpi generates its bindings with bindgen),
# from Debian's packages. Run by `make test` and `make build-mpi`; the
# default build needs none of it. Without root, ask for `apt-get install
# libopenmpi-dev openmpi-bin libclang-dev`.
exec "$(dirname "$0")/apt-ensure.sh" "the mpi feature" 1 libopenmpi-dev openmpi-bin libclang-dev
