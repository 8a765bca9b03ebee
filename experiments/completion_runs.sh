#!/bin/bash
# Completion-type ablations up to their first validation (step 450), the step the 32^3 completion's best.pt comes from.
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
until450() { out=$1; shift; "$@" & pid=$!; while kill -0 $pid 2>/dev/null; do grep -q '"event": "val".*"step": 450' $out/log.jsonl 2>/dev/null && grep -q '"file": "best.pt", "step": 450' $out/log.jsonl && { sleep 2; kill $pid; break; }; sleep 3; done; wait $pid; echo "== $out stopped $(date -u +%T)"; }
P=".venv/bin/pcfi train --data data_out/synth13 --preset cpu --batch-size 8 --no-progress"
C="--steps 900 --lr 3e-4 --lr-schedule cosine --warmup-steps 50 --eval-every 450 --val-items 200 --init-from runs/cpu-depth/best.pt"
until450 runs/cpu-pcn $P --out runs/cpu-pcn --stage pcn $C --resume > logs/train-cpu-pcn-resume.log 2>&1
until450 runs/cpu-grid16 $P --out runs/cpu-grid16 --stage completion $C --set completion.grid_k=16 > logs/train-cpu-grid16.log 2>&1
until450 runs/cpu-grid8 $P --out runs/cpu-grid8 --stage completion $C --set completion.grid_k=8 --set 'completion.conv_channels=[32,64,128]' --set 'completion.deconv_channels=[64,32,32]' > logs/train-cpu-grid8.log 2>&1
