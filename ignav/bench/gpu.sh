#!/usr/bin/env bash
# The GPU figures of docs/performance.md: `python -m ignav.bench all` on a machine with a GPU.
#
#   bash ignav/bench/gpu.sh wheels   where pip works: put the wheels (Python 3.12, x86-64) of
#                                    ignav's dependencies that a stock PyTorch image lacks in .whl/
#   bash ignav/bench/gpu.sh [ARGS]   on the GPU machine, from a copy of the repo: install .whl/
#                                    (if there) into /tmp/ignav-site, then run the benchmark;
#                                    ARGS go to `python -m ignav.bench all` (e.g. --tiny)
#
# The report goes to $OUT/ignav_bench_all.json (./ignav_bench_all.json without OUT), the log beside
# it. Python is `python3` (override with PYTHON=...); it must already have torch, transformers,
# lightning and numba, as PyTorch images do. Within 8 minutes by construction (stage budgets).
set -euo pipefail
cd "$(dirname "$0")/../.."
PYTHON=${PYTHON:-python3}
# What the stages import beyond a PyTorch image (torch, transformers, lightning, numba, numpy,
# matplotlib, imageio, tqdm are there); pins as in pyproject.toml.
WHEELS=(hydra-core==1.3.8 omegaconf==2.3.1 zarr==3.1.6 numcodecs==0.16.6 donfig==0.8.1.post1
  google-crc32c==1.9.1 gymnasium==1.4.0 farama-notifications==0.0.6)

if [ "${1:-}" = wheels ]; then
  platforms=()
  for p in manylinux_2_28 manylinux_2_27 manylinux_2_17 manylinux2014 manylinux1; do
    platforms+=(--platform "${p}_x86_64")
  done
  $PYTHON -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
    --implementation cp "${platforms[@]}" -d .whl "${WHEELS[@]}"
  # antlr4 4.9.3 (omegaconf's parser runtime) is published as source only: build its wheel here.
  $PYTHON -m pip wheel -q --no-deps antlr4-python3-runtime==4.9.3 -w .whl
  # Keep .whl/ out of commits (an ignored folder still travels where it is named to be carried).
  exclude=$(git rev-parse --git-path info/exclude 2>/dev/null || true)
  if [ -n "$exclude" ] && ! grep -qxF /.whl/ "$exclude" 2>/dev/null; then
    echo /.whl/ >>"$exclude"
  fi
  du -sh .whl
  exit 0
fi

if compgen -G ".whl/*.whl" >/dev/null; then
  $PYTHON -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target /tmp/ignav-site .whl/*.whl
  export PYTHONPATH=/tmp/ignav-site${PYTHONPATH:+:$PYTHONPATH}
fi
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
export PYTHONUNBUFFERED=1 HF_HUB_OFFLINE=1 WANDB_MODE=offline MPLBACKEND=Agg
export IGNAV_ROOT=${IGNAV_ROOT:-/tmp/ignav-root}
if ! $PYTHON -c "import hydra, zarr, gymnasium, ignav.bench.suite" 2>/dev/null; then
  echo "error: $PYTHON cannot import ignav's dependencies; run 'bash ignav/bench/gpu.sh wheels'" \
    "where pip works and bring .whl/ along" >&2
  exit 2
fi
dir=${OUT:-.}
command -v nvidia-smi >/dev/null && nvidia-smi >"$dir/nvidia-smi.txt" 2>&1 || true
set +e
$PYTHON -m ignav.bench all --out "$dir/ignav_bench_all.json" "$@" 2>&1 | tee "$dir/ignav_bench_all.log"
exit "${PIPESTATUS[0]}"
