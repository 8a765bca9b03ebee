#!/bin/bash
# The training runs behind docs/results.md section 7 (issue 15, session 5), in the order they ran, on a
# 2-core CPU shared with other jobs. Every run resumes exactly with the same command plus --resume.
set -e
cd "$(dirname "$0")/.."
P=.venv/bin/pcfi
D=data_out/synth13
export OMP_NUM_THREADS=1   # two runs side by side, one core each

# Depth first, alone: quarter-width depth network, L1 on relative depth (the reported MAE) instead of L2.
$P train --stage depth --data $D --out runs/depth-q25 --preset cpu --set depth.width=0.25 --steps 9000 --batch-size 8 \
  --lr 5e-4 --lr-schedule cosine --warmup-steps 200 --eval-every 1000 --val-items 260 --weight depth=0 --weight depth_l1=1 \
  --checkpoint-every-s 180 --max-minutes 130 --no-progress &

# Completion on cached ground-truth partial clouds (4 views per train object, 8 268 views; the cache is built
# on first use, 23 min here), with the surface head of the cpu-surface preset. It ran with keypoint_pool 1
# (the preset's later default is 2, which shapes no weight).
$P train --stage completion --data $D --out runs/comp-surface --preset cpu-surface --set completion.keypoint_pool=1 \
  --completion-cache data_out/ccache --cache-views 4 --steps 8000 --batch-size 8 --lr 5e-4 --lr-schedule cosine \
  --warmup-steps 100 --eval-every 500 --val-items 257 --checkpoint-every-s 180 --max-minutes 80 --no-progress
wait

# The two stages combined, unchanged (--steps 0), with the cpu-surface preset's key-point spreading (pool 2):
$P train --stage joint --data $D --out runs/surface-start --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/depth-q25/best.pt --init-from runs/comp-surface/best.pt --steps 0 --val-items 200 --preload lazy --no-progress
# Joint fine-tune, end to end with L_d + L_p (and L1 depth), started from the combination:
$P train --stage joint --data $D --out runs/joint-surface --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/surface-start/last.pt --steps 1500 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 20 \
  --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 300 --val-items 200 \
  --max-minutes 30 --checkpoint-every-s 180 --no-progress
