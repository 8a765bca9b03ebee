#!/bin/bash
# A/B of `pcfi reconstruct FOLDER` (100 example photos) between a base commit and this checkout,
# interleaved, same thread count: BASE=<commit> T=<threads> bench/ab_folder.sh
set -e
cd "$(dirname "$0")/.."
REPO=$PWD; BASE=${BASE:?set BASE to a commit}; T=${T:-1}; W=/tmp/pcfi-ab-$BASE
[ -d "$W" ] || git worktree add -q "$W" "$BASE"
[ -d /tmp/pcfi-ab-folder100 ] || .venv/bin/python -c "
import sys; sys.path.insert(0, '.')
from pathlib import Path; from bench.cli_runs import make_folder; make_folder(Path('/tmp/pcfi-ab-folder100'), 100)"
for r in 1 2; do
  for side in base this; do
    src=$REPO; [ $side = base ] && src=$W
    rm -rf /tmp/pcfi-ab-out
    s=$(date +%s.%N)
    (cd /tmp && OMP_NUM_THREADS=$T PYTHONPATH=$src "$REPO/.venv/bin/python" -m pc_from_image.cli.app reconstruct /tmp/pcfi-ab-folder100 \
       --masks /tmp/pcfi-ab-folder100/masks --out /tmp/pcfi-ab-out --weights "$REPO/weights/pcfi-cpu-surface-mix50.pt" > /dev/null 2>&1)
    e=$(date +%s.%N)
    python3 -c "print(f'$side run $r: {100/($e-$s):.2f} img/s')"
  done
done
