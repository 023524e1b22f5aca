#!/usr/bin/env bash
# Runs the same seeded commands with two `tacl` binaries and compares what
# they write: maps, a short training run of every method (with curriculum
# updates) and its resume, every evaluation protocol, the learning curve, the
# curriculum benchmark's quality figures, descriptors, the ONNX export, a
# depth student's distillation (with its resume, evaluation and export) and a
# tiny experiment's report. Timings (wall
# time, rates, seconds) are left out of the comparison; everything else must
# be equal. A refactoring that changes no behaviour passes.
#
#   scripts/same-behaviour.sh OLD_BIN NEW_BIN [WORK_DIR]
#
# Both binaries run in the same folder (WORK_DIR/run, then moved to
# WORK_DIR/a and WORK_DIR/b), so paths written into files are equal too.
# Takes about 5 minutes per binary on 2 cores. Exit 0: identical.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[ $# -ge 2 ] || { echo "usage: $0 OLD_BIN NEW_BIN [WORK_DIR]" >&2; exit 2; }
old=$(realpath "$1"); new=$(realpath "$2")
work=${3:-/tmp/tacl-same-behaviour}
for b in "$old" "$new"; do [ -x "$b" ] || { echo "error: $b: not an executable" >&2; exit 2; }; done
rm -rf "$work"; mkdir -p "$work"
cfg="$here/same-behaviour"
policy="$here/../assets/policies/go2-flat-cpu.safetensors"

run_all() {
  local bin=$1 out=$2
  rm -rf "$work/run"; mkdir -p "$work/run"
  (
    cd "$work/run"
    set -x
    "$bin" map --preset map-a --seed 1 --out maps/map-a > map-a.txt
    "$bin" map --preset map-hcl --seed 1 --out maps/map-hcl > map-hcl.txt
    sed -e "s|INIT_POLICY|$policy|" "$cfg/train.toml" > train.toml
    sed -e "s|INIT_POLICY|$policy|" "$cfg/experiment.toml" > experiment.toml
    cp "$cfg/protocol.toml" .
    for m in randst tacl tacl-nocvae; do
      "$bin" train --config train.toml --method "$m" --out "runs/$m" > "train-$m.txt"
    done
    # file: map-hcl's trajectories; hcl: HCL-E on map-hcl.
    sed -e 's/^preset = "map-a"/preset = "map-hcl"/' train.toml > train-hcl.toml
    printf '[tasks]\nsource = "hcl"\n' >> train-hcl.toml
    "$bin" train --config train-hcl.toml --out runs/hcl > train-hcl.txt
    grep -v '^preset\|^seed = 1' train.toml | sed -e '/^\[map.map_a\]/,$d' > train-file.toml
    printf 'dir = "maps/map-hcl"\n[tasks]\nsource = "file"\n' >> train-file.toml
    "$bin" train --config train-file.toml --out runs/file > train-file.txt
    # A resume continues the run.
    "$bin" train --resume --max-iterations 9 --out runs/tacl > train-tacl-resume.txt
    for p in map-a-climb approach random-feasible; do
      for m in tacl tacl-nocvae randst; do
        "$bin" eval --run "runs/$m" --protocol "$p" --protocol-config protocol.toml \
          --envs 16 --threads 2 --json "evals/$m-$p.json" > "eval-$m-$p.txt" 2>/dev/null
      done
    done
    "$bin" eval --run runs/tacl --checkpoint 3 --protocol random-feasible --protocol-config protocol.toml \
      --envs 16 --threads 2 --json evals/tacl-3-random-feasible.json > eval-tacl-3.txt 2>/dev/null
    for p in hcl-max hcl-levels random-feasible; do
      "$bin" eval --run runs/hcl --protocol "$p" --protocol-config protocol.toml \
        --envs 16 --threads 2 --json "evals/hcl-$p.json" > "eval-hcl-$p.txt" 2>/dev/null
    done
    "$bin" export --run runs/tacl --onnx export/tacl.onnx > export.txt
    # The depth student: a distillation of the TACL run, its resume, its
    # evaluation and its export.
    cp "$cfg/distill.toml" .
    "$bin" distill --config distill.toml --teacher runs/tacl --max-iterations 3 --out runs/student > distill.txt
    "$bin" distill --resume --max-iterations 5 --out runs/student > distill-resume.txt
    "$bin" eval --run runs/student --protocol random-feasible --protocol-config protocol.toml \
      --envs 4 --threads 2 --json evals/student-random-feasible.json > eval-student.txt 2>/dev/null
    "$bin" export --run runs/student --onnx export/student.onnx > export-student.txt
    "$bin" export --run runs/hcl --checkpoint 3 --onnx export/hcl-3.onnx > export-hcl.txt
    # Learning curves against steps (those against wall time differ by nature).
    "$bin" plot --run runs/tacl --out plots > /dev/null
    rm plots/learning-curve-wall.png plots/episode-length.png
    "$bin" bench curriculum --json bench/curriculum.json --figures bench/figures > /dev/null 2>&1
    "$bin" descriptors --map maps/map-a --trajectories "$cfg/trajectories.json" --out descriptors > descriptors.txt
    # A tiny experiment: two methods, three protocols, its report.
    "$bin" experiment --config experiment.toml --out experiment > experiment.txt 2>/dev/null
  ) > "$work/$out.log" 2>&1 || { echo "error: $bin failed; see $work/$out.log" >&2; tail -20 "$work/$out.log" >&2; exit 1; }
  rm -rf "$work/run/experiment/runs"/*/tb "$work/run/runs"/*/tb
  mv "$work/run" "$work/$out"
}

echo "running $old ..." >&2
run_all "$old" a
echo "running $new ..." >&2
run_all "$new" b
python3 "$cfg/compare.py" "$work/a" "$work/b"
