#!/bin/bash
# Ablation training queue (nice 19: takes only the cycles the PSGN run leaves idle).
cd "$(dirname "$0")/../.."
P=".venv/bin/pcfi train --data data_out/synth13 --preset cpu --batch-size 8 --no-progress"
C="--steps 900 --lr 3e-4 --lr-schedule cosine --warmup-steps 50 --eval-every 450 --val-items 200 --init-from runs/cpu-depth/best.pt"
run() { name=$1; shift; [ -f runs/$name/last.pt ] && grep -q '"event": "end"' runs/$name/log.jsonl 2>/dev/null && return; echo "== $name $(date -u +%T)"; /usr/bin/time -f "$name wall %e s" nice -n 19 $P --out runs/$name "$@" > logs/train-$name.log 2>&1; echo "== $name done $(date -u +%T) rc $?"; }
run cpu-pcn --stage pcn $C
run cpu-grid16 --stage completion $C --set completion.grid_k=16
run cpu-grid8 --stage completion $C --set completion.grid_k=8 --set 'completion.conv_channels=[32,64,128]' --set 'completion.deconv_channels=[64,32,32]'
J="--stage joint --init-from runs/cpu-norefine/last.pt --steps 400 --lr 1e-4 --lr-schedule cosine --warmup-steps 50 --eval-every 0 --val-items 200 --weight chamfer=10"
run cpu-refine-on $J
run cpu-refine-off $J --weight partial_to_full=0 --weight projection=0
