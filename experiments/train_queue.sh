#!/bin/bash
# Training runs of the ablations in docs/results.md, one after the other; a finished run is skipped.
# Every completion-type run repeats the recipe of the shipped model's completion stage (900 steps,
# lr 3e-4 cosine, warm-up 50) on top of the same pretrained depth network (runs/cpu-depth/best.pt).
# The refinement pair continues the same pretrained depth + completion pair (runs/cpu-norefine)
# for 150 joint steps, with and without the two refinement terms L_d and L_p.
# Usage: experiments/train_queue.sh [RUN...]   (e.g. cpu-refine-on cpu-refine-off)
cd "$(dirname "$0")/.."
P=".venv/bin/pcfi train --data data_out/synth13 --preset cpu --batch-size 8 --no-progress"
C="--steps 900 --lr 3e-4 --lr-schedule cosine --warmup-steps 50 --eval-every 450 --val-items 200 --init-from runs/cpu-depth/best.pt"
J="--stage joint --init-from runs/cpu-norefine/last.pt --steps 150 --lr 1e-4 --lr-schedule cosine --warmup-steps 15 --eval-every 0 --val-items 200 --weight chamfer=10"
ONLY=" $* "  # run only the named runs (default: all, in this order)
run() {
  name=$1; shift
  if [ "$ONLY" != "  " ] && [[ "$ONLY" != *" $name "* ]]; then return; fi
  if grep -q '"event": "end"' runs/$name/log.jsonl 2>/dev/null; then echo "== $name already done"; return; fi
  echo "== $name start $(date -u +%T)"
  /usr/bin/time -f "$name wall %e s" ${NICE:-} $P --out runs/$name "$@" > logs/train-$name.log 2>&1
  echo "== $name end $(date -u +%T) rc $?"
}
run cpu-pcn --stage pcn $C
run cpu-grid16 --stage completion $C --set completion.grid_k=16
run cpu-grid8 --stage completion $C --set completion.grid_k=8 --set 'completion.conv_channels=[32,64,128]' --set 'completion.deconv_channels=[64,32,32]'
run cpu-refine-on $J
run cpu-refine-off $J --weight partial_to_full=0 --weight projection=0
