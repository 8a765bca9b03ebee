#!/bin/bash
# The training runs behind docs/results.md section 8 (issue 15, session 6), in the order they ran, on a
# 2-core CPU shared with other jobs (helpers' tests), one torch thread per run.
set -e
cd "$(dirname "$0")/.."
P=.venv/bin/pcfi
M=data_out/mix50   # pcfi meshes mix --synth data_out/synth13 --real data_out/real-meshes --real-share 0.5 --out data_out/mix50
export OMP_NUM_THREADS=1

# Depth on the mixed set, from session 5's depth run (runs/depth-q25, 56 000 synth13 samples). The first
# attempt (runs/depth-mix, lr 3e-4 cosine over 12 000 steps) was stopped at step 856 to change the plan; its
# last.pt starts the second, with a schedule sized to the session:
$P train --stage depth --data $M --out runs/depth-mix --preset cpu --set depth.width=0.25 --init-from runs/depth-q25/last.pt \
  --steps 12000 --batch-size 8 --lr 3e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 150 --preload lazy --no-progress &   # killed at step 856
$P train --stage depth --data $M --out runs/depth-mix2 --preset cpu --set depth.width=0.25 --init-from runs/depth-mix/last.pt \
  --steps 7000 --batch-size 8 --lr 3e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 95 --preload lazy --no-progress &

# Completion on partial clouds that the released depth network predicts (--cache-depth-from): 6 views of each of the
# 1 212 train objects of the mixed set, cached on first use; started from the released completion. Stopped by SIGTERM
# at step 581 and resumed with a schedule sized to the session (--steps 3600):
$P train --stage completion --data $M --out runs/comp-pred-mix --preset cpu-surface --set depth.width=0.25 \
  --init-from weights/pcfi-cpu-surface-synth13.pt --completion-cache data_out/ccache-pred-mix --cache-views 6 \
  --cache-depth-from weights/pcfi-cpu-surface-synth13.pt --steps 3600 --batch-size 8 --lr 3e-4 --lr-schedule cosine \
  --warmup-steps 100 --eval-every 500 --val-items 257 --checkpoint-every-s 180 --max-minutes 90 --preload lazy --no-progress  # (+ --resume)
wait

# Each network into one checkpoint (--steps 0) and validated on 200 val views of each domain, for the choice:
O="--stage joint --preset cpu-surface --set depth.width=0.25 --steps 0 --val-items 200 --preload lazy --no-progress"
for d in synth13 real-meshes; do
  $P train $O --data data_out/$d --out runs/comb0-$d --init-from weights/pcfi-cpu-surface-synth13.pt              # the session-5 release
  $P train $O --data data_out/$d --out runs/combA-$d --init-from runs/depth-mix2/best.pt --init-from runs/comp-pred-mix/best.pt
  $P train $O --data data_out/$d --out runs/combB-$d --init-from weights/pcfi-cpu-surface-synth13.pt --init-from runs/comp-pred-mix/best.pt
done
# Joint fine-tune of A on the mixed set (one thread, beside the fine-tuning runs below), then validated the same way:
$P train --stage joint --data $M --out runs/joint-mix --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/combA-synth13/last.pt --steps 450 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 20 \
  --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 150 --val-items 200 \
  --max-minutes 25 --checkpoint-every-s 180 --preload lazy --no-progress
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/combJ-$d --init-from runs/joint-mix/best.pt; done
$P export runs/joint-mix/best.pt --out weights/pcfi-cpu-surface-mix50.pt

# Pix3D's experiment re-staged on the real-mesh domain: the session-5 release (procedural shapes only) fine-tuned on
# the real-mesh train renders' images and masks only (no depth, no 3D), with labelled synth13 batches rehearsed
# (section 6d's recipe), and its rehearsal-only control:
C="--data synth:data_out/real-meshes --weights weights/pcfi-cpu-surface-synth13.pt --source synth:data_out/synth13 --train all
   --steps 200 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 20 --val-fraction 0.02 --eval-every 200 --log-every 20 --no-progress"
$P finetune $C --target-weight 100 --out runs/ft-real-mixed200
$P finetune $C --target-weight 0 --out runs/ft-real-ctrl200

# Test scores (390 evenly spaced test views):
E="--split test --limit 390 --no-progress"
$P evaluate --weights weights/pcfi-cpu-surface-mix50.pt --data data_out/synth13 $E --out eval_out/s6-synth
$P evaluate --weights weights/pcfi-cpu-surface-mix50.pt --data data_out/real-meshes $E --out eval_out/s6-real
$P evaluate --weights runs/ft-real-mixed200/last.pt --weights runs/ft-real-ctrl200/last.pt --data data_out/real-meshes $E --out eval_out/s6-ft

# Left running at the end of session 6 (resume with the same command plus --resume): the joint stage, longer.
$P train --stage joint --data $M --out runs/joint-mix-long --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/joint-mix/best.pt --steps 6000 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 20 \
  --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 500 --val-items 200 \
  --max-minutes 600 --checkpoint-every-s 180 --preload lazy --no-progress   # OMP_NUM_THREADS=2

# ---- Session 7 (docs/results.md section 9) ----
# The joint run above, resumed with --resume; stopped by SIGTERM at step 1232 and resumed with its schedule cut to
# --steps 2700 (the cosine recomputed from there), so that it decays within the session:
$P train --stage joint --data $M --out runs/joint-mix-long --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/joint-mix/best.pt --steps 2700 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 20 \
  --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 500 --val-items 200 \
  --max-minutes 600 --checkpoint-every-s 180 --preload lazy --no-progress --resume &
# PSGN on the same mixed data, from the procedural-only PSGN (weights/psgn-cpu-synth13.pt, 106 min), beside it;
# first with --steps 7000, stopped by SIGTERM at step 2118 and resumed with --steps 4700 for the same reason:
$P train --stage psgn --data $M --out runs/psgn-mix50 --preset cpu --init-from weights/psgn-cpu-synth13.pt \
  --steps 4700 --batch-size 8 --lr 1e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 200 \
  --max-minutes 150 --checkpoint-every-s 180 --preload lazy --no-progress --resume &
wait
# Left running at the end of session 7 (one thread, niced; resume with the same command plus --resume): the depth
# network of the session-7 release, longer on mix50, for the next joint stage.
$P train --stage depth --data $M --out runs/depth-mix3 --preset cpu-surface --set depth.width=0.25 \
  --init-from weights/pcfi-cpu-surface-mix50.pt --steps 20000 --batch-size 8 --lr 2e-4 --lr-schedule cosine \
  --warmup-steps 100 --eval-every 1000 --val-items 260 --weight depth=0 --weight depth_l1=1 \
  --checkpoint-every-s 180 --max-minutes 900 --preload lazy --no-progress
# (Resumed in session 8 with --steps 9000; its val depth L1 at step 1000 was 0.1730, worse than its start, and the run
# was lost with that session's machine before it finished.)

# ---- Session 9 (docs/results.md section 10) ----
# The data again on a new machine (same seeds and sources; the release's synth13 test score came back to the digit):
#   pcfi synth --out data_out/synth13 -n 200 --views 12 --size 128 --seed 0 -j 2
#   pcfi meshes import --out data_out/meshes && pcfi render --meshes data_out/meshes --out data_out/real-meshes --views 12 --size 128 -j 2
#   pcfi meshes mix --synth data_out/synth13 --real data_out/real-meshes --real-share 0.5 --out data_out/mix50
# Flip test on the release, no training: the same weights with depth.flip_test=true.
$P export weights/pcfi-cpu-surface-mix50.pt --out runs/flip9.pt --set depth.flip_test=true
# The controlled 3D-2D refinement pair at the release's operating point: 600 joint steps from the release, side by side
# (one thread each), identical but for L_d + L_p (partial_to_full, projection) off in the second.
R="--stage joint --data $M --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt
   --steps 600 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1
   --gt-points 4096 --eval-every 300 --val-items 200 --checkpoint-every-s 180 --max-minutes 90 --preload lazy --no-progress --seed 0"
$P train $R --out runs/refine-on9 &
$P train $R --weight partial_to_full=0 --weight projection=0 --out runs/refine-off9 &
wait
# Each into one checkpoint on 200 val views of each domain (--steps 0, as in session 6), the release too:
for run in release=weights/pcfi-cpu-surface-mix50.pt on9=runs/refine-on9/best.pt off9=runs/refine-off9/best.pt; do
  for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val9-${run%%=*}-$d --init-from ${run#*=}; done
done
# Centre heads fitted alone on the release's frozen encoder (the center stage), grid and mean, side by side:
C="--stage center --data $M --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt --steps 4000
   --batch-size 32 --lr 1e-3 --lr-schedule cosine --warmup-steps 50 --eval-every 1000 --val-items 520 --checkpoint-every-s 180
   --preload memory --no-progress --seed 0"
$P train $C --set depth.center_pool=grid --out runs/center-grid9 &
$P train $C --set depth.center_pool=mean --out runs/center-mean9 &
wait
$P train --stage center --data $M --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt \
  --steps 0 --val-items 520 --preload lazy --no-progress --out runs/center-release9    # the release's own head, same val views
for d in synth13 real-meshes; do
  $P train $O --set depth.center_pool=grid --data data_out/$d --out runs/val9-grid9-$d --init-from runs/center-grid9/best.pt
  $P train $O --data data_out/$d --out runs/val9-mean9-$d --init-from runs/center-mean9/best.pt
done
# 300 joint steps from the grid-head network (OMP_NUM_THREADS=2):
$P train --stage joint --data $M --preset cpu-surface --set depth.width=0.25 --set depth.center_pool=grid \
  --init-from runs/center-grid9/best.pt --steps 300 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 20 \
  --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 0 --val-items 200 \
  --checkpoint-every-s 180 --max-minutes 30 --preload lazy --no-progress --seed 0 --out runs/joint-grid9
# Test of the flip test, 390 views of each split, then the release:
$P evaluate --weights weights/pcfi-cpu-surface-mix50.pt --weights runs/flip9.pt --data data_out/synth13 $E --out eval_out/s9-flip-synth
$P evaluate --weights weights/pcfi-cpu-surface-mix50.pt --weights runs/flip9.pt --data data_out/real-meshes $E --out eval_out/s9-flip-real
$P export weights/pcfi-cpu-surface-mix50.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true

# ---- Session 10 (docs/results.md section 11) ----
# The release's depth network, longer on mix50 (56 000 samples, lr 1e-4 cosine; first started with --steps 10000, stopped by SIGTERM at step ~220 and resumed with --resume --steps 7000 to fit the session), as a controlled pair side by side (one
# thread each, same seed and data order): masked L1 alone, and L1 + the multi-scale gradient term (depth_grad).
D="--stage depth --data $M --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt
   --steps 7000 --batch-size 8 --lr 1e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260
   --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 110 --preload memory --no-progress --seed 0"
$P train $D --out runs/depth10a &
$P train $D --weight depth_grad=1 --out runs/depth10b &   # stopped by SIGTERM at step 1554 (after its step-1000 val) for the next run
# The start's own val numbers (same 260 views, no update):
$P train ${D/--steps 7000/--steps 0} --preload lazy --out runs/depth10-start
# A wider depth network from the release's (models/widen.py; twice the width, 4x the parameters), beside depth10a with the
# same settings (--steps 4000); stopped by SIGTERM at step 1387:
$P export weights/pcfi-cpu-surface-mix50.pt --out runs/widen10/start-w050.pt --dtype float32 --set depth.width=0.5
$P train --stage depth --data $M --preset cpu-surface --set depth.width=0.5 --init-from runs/widen10/start-w050.pt \
  --steps 4000 --batch-size 8 --lr 1e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 130 --preload memory --no-progress --seed 0 --out runs/depth10w
# The same as depth10a with every view also mirrored (--mirror), in depth10w's place:
$P train $D --mirror --out runs/depth10m
# The release's networks with depth10a's depth network (no update), on 200 val views of each domain:
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val10-a-$d --init-from runs/depth10a/best.pt; done
# Fresh procedural objects: 600 per category (objects 0-199 are synth13's, same hash split), and the depth stage on them:
$P synth --out data_out/synth600 -n 600 --views 12 --size 128 --seed 0 -j 1
$P train ${D/$M/data_out/synth600} --steps 5000 --max-minutes 42 --preload lazy --out runs/depth10s   # stopped by SIGTERM at step 3396
$P train ${D/$M/data_out/synth600} --steps 0 --preload lazy --out runs/depth10s-start                   # its start on the same val views
# The joint fine-tune that realigns the completion with depth10m's depth network (session 6's recipe; resumed once with
# OMP_NUM_THREADS=2 after step ~100):
$P train --stage joint --data $M --out runs/joint10m --preset cpu-surface --set depth.width=0.25 --init-from runs/depth10m/best.pt \
  --steps 450 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1 \
  --gt-points 4096 --eval-every 0 --val-items 200 --checkpoint-every-s 180 --max-minutes 30 --preload lazy --no-progress --seed 0
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val10-j-$d --init-from runs/joint10m/last.pt; done
# The release (val better on both domains) and its test scores:
$P export runs/joint10m/last.pt --out runs/joint10m-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do $P evaluate --weights runs/joint10m-flip.pt --data data_out/$d $E --out eval_out/s10-$d; done
$P export runs/joint10m/last.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true

# ---- Session 11 (docs/results.md section 12) ----
# More views of every library model (new cameras, materials, lights, backgrounds; each model keeps its split) and a mix
# that keeps nearly every real render beside the fresh procedural shapes of synth600:
$P render --meshes data_out/meshes --out data_out/real-meshes-s1 --views 12 --size 128 --seed 1 --split-seed 0 -j 2
$P render --meshes data_out/meshes --out data_out/real-meshes-s2 --views 12 --size 128 --seed 2 --split-seed 0 -j 2
$P meshes mix --synth data_out/synth600 --real data_out/real-meshes --real data_out/real-meshes-s1 --real data_out/real-meshes-s2 \
  --real-share 0.25 --out data_out/mixf25
# The start's per-domain depth error (the release's network without the flip test):
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/joint10m/last.pt > docs/results/session11/depth_error_start_$d.md; done
# Where the Chamfer gap is (docs/results.md section 12a): CD split into accuracy / completeness, the release against PSGN,
# then the release's completion fed the true depth and centre:
.venv/bin/python experiments/chamfer_split.py --data data_out/synth13 --split test --items 130 \
  --weights weights/pcfi-cpu-surface-mix50.pt --weights weights/psgn-cpu-synth13.pt > docs/results/session11/chamfer_split_synth13_test.md
.venv/bin/python experiments/chamfer_split.py --data data_out/synth13 --split test --items 130 \
  --oracle weights/pcfi-cpu-surface-mix50.pt > docs/results/session11/chamfer_split_synth13_test_oracle.md
# The depth stage from the release on mixf25, every view also mirrored (two threads; a first run of it was lost with the
# machine at step ~7 000; this is the second, on the data made again by the commands above):
D11="--stage depth --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt --steps 10000
   --batch-size 8 --lr 1e-4 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260 --weight depth=0
   --weight depth_l1=1 --checkpoint-every-s 180 --preload lazy --no-progress --seed 0 --mirror"
OMP_NUM_THREADS=2 $P train $D11 --data data_out/mixf25 --max-minutes 75 --out runs/depth11
# Its start on the same val views (no update):
$P train --stage depth --data data_out/mixf25 --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth11-start
.venv/bin/python experiments/curves.py --run runs/depth11-start --run runs/depth11 --metric depth_l1 --flat-plane data_out/mixf25 \
  --out docs/images/curve_depth11.png > docs/results/session11/curve_depth11.md
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/depth11/best.pt > docs/results/session11/depth_error_d11_$d.md; done
# The joint fine-tune that realigns the completion (session 6's recipe, two threads). It stopped at step ~380 on a view with
# an empty mask (fixed in models/pipeline.py, centre_for_empty) and was resumed from its step-321 checkpoint with --resume:
J11="--stage joint --preset cpu-surface --set depth.width=0.25 --steps 450 --batch-size 8 --lr 5e-5 --lr-schedule cosine
   --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 0 --val-items 200
   --checkpoint-every-s 180 --max-minutes 25 --preload lazy --no-progress --seed 0"
OMP_NUM_THREADS=2 $P train $J11 --data data_out/mixf25 --out runs/joint11 --init-from runs/depth11/best.pt   # (+ --resume)
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val11-j450-$d --init-from runs/joint11/last.pt; done
# The release (val better on both domains) and its test scores:
$P export runs/joint11/last.pt --out runs/joint11-450-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do $P evaluate --weights runs/joint11-450-flip.pt --data data_out/$d $E --out eval_out/s11-450-$d; done
$P export runs/joint11/last.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
# PSGN on mixf25 from the procedural-only PSGN (weights/psgn-cpu-synth13.pt): first one thread beside the CI run, stopped by
# SIGTERM at step 266 and resumed with two threads, then at step 443 resumed with its schedule cut to the session (--steps 3600):
S11="--stage psgn --preset cpu --init-from weights/psgn-cpu-synth13.pt --batch-size 8 --lr 1e-4 --lr-schedule cosine
   --warmup-steps 100 --eval-every 1000 --val-items 200 --checkpoint-every-s 180 --preload lazy --no-progress --seed 0"
OMP_NUM_THREADS=2 $P train $S11 --data data_out/mixf25 --out runs/psgn-mixf25 --steps 3600 --max-minutes 35   # (+ --resume)
for d in synth13 real-meshes; do $P evaluate --weights runs/psgn-mixf25/best.pt --data data_out/$d $E --out eval_out/s11-psgn-$d; done
# The views of mixf25 whose mask has fewer than 20 pixels (docs/data.md):
.venv/bin/python experiments/empty_views.py --data data_out/mixf25 --min-pixels 20 > docs/results/session11/empty_views_mixf25.json

# ---- Session 11, third try (docs/results.md section 12e) ----
# The data again on a new machine, and twice the procedural objects (objects 0-599 of every category are synth600's,
# same hash split; 600-1199 are new), mixed with the three real-mesh renders:
#   pcfi synth --out data_out/synth13 -n 200 --views 12 --size 128 --seed 0 -j 2; pcfi meshes import --out data_out/meshes
#   pcfi render ... (the three renders above)
$P synth --out data_out/synth1200 -n 1200 --views 12 --size 128 --seed 0 -j 2
$P meshes mix --synth data_out/synth1200 --real data_out/real-meshes --real data_out/real-meshes-s1 --real data_out/real-meshes-s2 \
  --real-share 0.25 --out data_out/mixf12
# The depth stage from the first session-11 release on mixf12, as runs/depth11 (two threads, stopped by --max-minutes 62
# at step 9 699), its start on the same val views, the curve and the per-domain error:
OMP_NUM_THREADS=2 $P train $D11 --data data_out/mixf12 --max-minutes 62 --out runs/depth12
$P train --stage depth --data data_out/mixf12 --preset cpu-surface --set depth.width=0.25 --init-from weights/pcfi-cpu-surface-mix50.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth12-start
.venv/bin/python experiments/curves.py --run runs/depth12-start --run runs/depth12 --metric depth_l1 --flat-plane data_out/mixf12 \
  --out docs/images/curve_depth12.png > docs/results/session11/curve_depth12.md
$P export weights/pcfi-cpu-surface-mix50.pt --out runs/rel11-noflip.pt --set depth.flip_test=false   # the start, no flip test
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/rel11-noflip.pt --weights runs/depth12/best.pt > docs/results/session11/depth_error_d12_$d.md; done
# The joint fine-tune (two threads, 16 min), the val check, test and the release:
OMP_NUM_THREADS=2 $P train $J11 --data data_out/mixf12 --out runs/joint12 --init-from runs/depth12/best.pt
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val12-j450-$d --init-from runs/joint12/last.pt; done
$P export runs/joint12/last.pt --out runs/joint12-450-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do $P evaluate --weights runs/joint12-450-flip.pt --data data_out/$d $E --out eval_out/s12-450-$d; done
$P export runs/joint12/last.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
# PSGN on the same data, from the procedural-only PSGN (two threads, 33 min), and its test scores:
OMP_NUM_THREADS=2 $P train $S11 --data data_out/mixf12 --out runs/psgn-mixf12 --steps 3000 --max-minutes 36
for d in synth13 real-meshes; do $P evaluate --weights runs/psgn-mixf12/best.pt --data data_out/$d $E --out eval_out/s12-psgn-$d; done

# ---- Session 12 (docs/results.md section 13) ----
# The depth stage from session 11's depth run at a lower restart rate, a new data order (seed 1), and the same with the
# photometric augmentation (--color-jitter 1): two runs side by side, one thread each, same schedule:
D12="--stage depth --data data_out/mixf12 --preset cpu-surface --set depth.width=0.25 --init-from runs/depth12/best.pt
   --steps 9000 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260
   --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 80 --preload lazy --no-progress --seed 1 --mirror"
OMP_NUM_THREADS=1 $P train $D12 --out runs/depth13a &
OMP_NUM_THREADS=1 $P train $D12 --color-jitter 1.0 --out runs/depth13b &
wait
# The views under 20 mask pixels of the three real-mesh renders, rendered again as stored and with camera redraws:
for d in real-meshes real-meshes-s1 real-meshes-s2; do .venv/bin/python experiments/empty_views.py --data data_out/$d --min-pixels 20 \
  --rerender data_out/meshes > docs/results/session12/redraws_$d.json; done
# depth13b was stopped by SIGTERM at step 3 378 and depth13a (SIGTERM at step 3 761) resumed with two threads:
OMP_NUM_THREADS=2 $P train $D12 --out runs/depth13a --resume
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/depth12/best.pt --weights runs/depth13a/best.pt --weights runs/depth13b/best.pt > docs/results/session12/depth_error_d13_$d.md; done
.venv/bin/python experiments/curves.py --run runs/depth13a --run runs/depth13b --metric depth_l1 --flat-plane data_out/mixf12 \
  --out docs/images/curve_depth13.png > docs/results/session12/curve_depth13.md
# The joint stage three times as long (two threads, 39 min; best.pt = step 900 on the run's val Chamfer), its val check,
# the release and its test scores:
J12="--stage joint --preset cpu-surface --set depth.width=0.25 --steps 1350 --batch-size 8 --lr 5e-5 --lr-schedule cosine
   --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 450 --val-items 200
   --checkpoint-every-s 180 --max-minutes 52 --preload lazy --no-progress --seed 0"
OMP_NUM_THREADS=2 $P train $J12 --data data_out/mixf12 --out runs/joint13 --init-from runs/depth13a/best.pt
for d in synth13 real-meshes; do $P train $O --data data_out/$d --out runs/val13-$d --init-from runs/joint13/best.pt; done
$P export runs/joint13/best.pt --out runs/joint13-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do $P evaluate --weights runs/joint13-flip.pt --data data_out/$d $E --out eval_out/s13-$d; done
$P export runs/joint13/best.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
# The release's Chamfer split into accuracy and completeness, and its completion from true depth and centre:
.venv/bin/python experiments/chamfer_split.py --data data_out/synth13 --split test --items 130 \
  --weights weights/pcfi-cpu-surface-mix50.pt --weights weights/psgn-cpu-synth13.pt > docs/results/session12/chamfer_split_synth13_test.md
.venv/bin/python experiments/chamfer_split.py --data data_out/synth13 --split test --items 130 \
  --oracle weights/pcfi-cpu-surface-mix50.pt > docs/results/session12/chamfer_split_synth13_test_oracle.md
# After the release, depth13b resumed to the end of its schedule (one thread from step 3 378, SIGTERM at 4 094, then two
# threads), and the depth_error and curves commands above run again with it finished:
OMP_NUM_THREADS=2 $P train $D12 --color-jitter 1.0 --out runs/depth13b --resume
# ---- Session 13 (docs/results.md section 14) ----
# Where the pipeline's Chamfer error is: the release's completion fed each mix of predicted and true depth and centre:
.venv/bin/python experiments/error_budget.py --data data_out/synth13 --split test --items 130 \
  --weights weights/pcfi-cpu-surface-mix50.pt > docs/results/session13/error_budget_synth13_test.md
# The centre depth calibrated on 520 mixf12 val views (a = 0.2339, b = 0.0254, c = 0.8106), and its test scores:
$P calibrate weights/pcfi-cpu-surface-mix50.pt --data data_out/mixf12 --items 520 --out runs/rel-cal.pt
for d in synth13 real-meshes; do $P evaluate --weights runs/rel-cal.pt --data data_out/$d $E --out eval_out/s14-cal-$d; done
# A joint stage with the calibration on, from the session-12 release's training checkpoint (two threads):
J13="--stage joint --preset cpu-surface --set depth.width=0.25 --steps 1800 --batch-size 8 --lr 4e-5 --lr-schedule cosine
   --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1 --gt-points 4096 --eval-every 450 --val-items 200
   --checkpoint-every-s 180 --max-minutes 75 --preload lazy --no-progress --seed 1"
OMP_NUM_THREADS=2 $P train $J13 --data data_out/mixf12 --out runs/joint15 --init-from runs/joint13/best.pt \
  --set 'depth.center_depth_fit=[0.23390841489982284, 0.02540004383158645, 0.8106217646604362]'
# Its best (step 900 on the run's val Chamfer) with the flip test; the calibration it was trained with is stored in its config.
# (Fitted again on it, `pcfi calibrate runs/j15-flip.pt --data data_out/mixf12 --items 520 --out runs/j15-cal.pt` gives
# a = 0.1774, b = 0.0704, c = 0.8273 and no lower error on the fit's views, 0.0543 vs 0.0541, so the trained-with fit stays.)
$P export runs/joint15/best.pt --out runs/j15-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do $P evaluate --weights runs/j15-flip.pt --data data_out/$d $E --out eval_out/s14-j15-$d; done
# The release's error budget (as the first command of this session, with the new file):
.venv/bin/python experiments/error_budget.py --data data_out/synth13 --split test --items 130 \
  --weights weights/pcfi-cpu-surface-mix50.pt > docs/results/session13/error_budget_synth13_test_release.md
# Release picked on val (200 views of each domain, flip test and the calibration on, --steps 0):
O13="--stage joint --preset cpu-surface --set depth.width=0.25 --set depth.flip_test=true
   --set depth.center_depth_fit=[0.23390841489982284,0.02540004383158645,0.8106217646604362] --steps 0 --val-items 200 --preload lazy --no-progress"
for w in rel-cal j15-flip; do for d in synth13 real-meshes; do $P train $O13 --data data_out/$d --out runs/val15-$w-$d --init-from runs/$w.pt; done; done
$P export runs/joint15/best.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
# The release's completion from true depth and centre (oracle):
$P evaluate --weights weights/pcfi-cpu-surface-mix50.pt --data data_out/synth13 --split test --limit 390 --depth-source gt --out eval_out/s14-oracle
# Probe after the release: 900 more joint steps at half the rate (val 17.554 / 17.573 vs the release's 17.365; not exported):
OMP_NUM_THREADS=2 $P train ${J13/--steps 1800/--steps 900} --lr 2e-5 --seed 2 --max-minutes 32 --data data_out/mixf12 --out runs/joint16 \
  --init-from runs/joint15/best.pt --set 'depth.center_depth_fit=[0.23390841489982284, 0.02540004383158645, 0.8106217646604362]'

# ---- Session 14 (docs/results.md section 15) ----
# The data again on a new machine (27 min with -j 2; the commands of "Session 11, third try" and above):
#   pcfi meshes import --out data_out/meshes; the three pcfi render calls; pcfi synth (synth13, synth1200); pcfi meshes mix (mixf12)
# Every session-14 run starts from the session-13 file (weights/ holds session 14's since its export below):
git show 5ab8dce:weights/pcfi-cpu-surface-mix50.pt > runs/rel13.pt
# Its own centre loss on 520 mixf12 val views (the reference row), then a grid centre head fitted alone on its
# frozen encoder with the identity depth fit, mirrored views (two threads, 26 min):
$P train --stage center --data data_out/mixf12 --preset cpu-surface --set depth.width=0.25 \
  --init-from runs/rel13.pt --steps 0 --val-items 520 --preload lazy --no-progress --out runs/center17-release
C14="--stage center --data data_out/mixf12 --preset cpu-surface --set depth.width=0.25 --set depth.center_pool=grid
   --set depth.center_depth_fit=[1,0,0] --init-from runs/rel13.pt --steps 2500 --batch-size 32 --lr 1e-3
   --lr-schedule cosine --warmup-steps 50 --eval-every 500 --val-items 520 --checkpoint-every-s 180 --max-minutes 30
   --preload lazy --no-progress --seed 0 --mirror"
OMP_NUM_THREADS=2 $P train $C14 --out runs/center17
# Its centre depth calibrated on the same 520 val views (a = 0.2503, b = 0.0169, c = 0.8007):
$P calibrate runs/center17/best.pt --data data_out/mixf12 --items 520 --out runs/center17-cal.pt --json > runs/center17-cal.json
# A joint stage with the grid head and that calibration (session 13's recipe, 1 350 steps, two threads):
FIT14='[0.2502931041632982,0.01687453536144412,0.8006979959449528]'
J14="--stage joint --preset cpu-surface --set depth.width=0.25 --set depth.center_pool=grid --set depth.center_depth_fit=$FIT14
   --steps 1350 --batch-size 8 --lr 4e-5 --lr-schedule cosine --warmup-steps 20 --weight chamfer=10 --weight depth=0 --weight depth_l1=1
   --gt-points 4096 --eval-every 450 --val-items 200 --checkpoint-every-s 180 --max-minutes 52 --preload lazy --no-progress --seed 1"
OMP_NUM_THREADS=2 $P train $J14 --data data_out/mixf12 --out runs/joint17 --init-from runs/center17/best.pt
# Its best (step 1 350) with the flip test, picked on 200 val views of each domain against the session-13 release
# (flip test and each file's calibration on, --steps 0), tested, and released:
$P export runs/joint17/best.pt --out runs/j17-flip.pt --set depth.flip_test=true
O14="--stage joint --preset cpu-surface --set depth.width=0.25 --set depth.flip_test=true --set depth.center_pool=grid
   --set depth.center_depth_fit=$FIT14 --steps 0 --val-items 200 --preload lazy --no-progress"
for d in synth13 real-meshes; do
  $P train $O14 --data data_out/$d --out runs/val17-j17-$d --init-from runs/j17-flip.pt
  $P train $O13 --data data_out/$d --out runs/val17-rel-$d --init-from runs/rel13.pt   # the session-13 file
done
for d in synth13 real-meshes; do $P evaluate --weights runs/j17-flip.pt --data data_out/$d $E --out eval_out/s15-j17-$d; done
$P export runs/joint17/best.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
# The release's error budget and the focal-length ablation of section 3 with it:
.venv/bin/python experiments/error_budget.py --data data_out/synth13 --split test --items 130 \
  --weights weights/pcfi-cpu-surface-mix50.pt > docs/results/session14/error_budget_synth13_test_release.md
.venv/bin/python experiments/robustness.py --weights weights/pcfi-cpu-surface-mix50.pt --data data_out/synth13 --limit 104 \
  --only focal --out docs/results/session14
# The calibration held to a + b = 1 (z_c proportional to fx) against the stored one, on val and test views:
.venv/bin/python experiments/calibration_fits.py --weights weights/pcfi-cpu-surface-mix50.pt --fit-data data_out/mixf12 --items 520 \
  --test synth13=data_out/synth13 --test real=data_out/real-meshes > docs/results/session14/calibration_fits.md
# The centre loss on the same 520 val views with each head's calibration on:
CL="--stage center --data data_out/mixf12 --preset cpu-surface --set depth.width=0.25 --steps 0 --val-items 520 --preload lazy --no-progress"
$P train $CL --set 'depth.center_depth_fit=[0.23390841489982284,0.02540004383158645,0.8106217646604362]' --init-from runs/rel13.pt --out runs/center17-release-cal
$P train $CL --set depth.center_pool=grid --set depth.center_depth_fit=$FIT14 --init-from runs/center17/best.pt --out runs/center17-cal-val
$P train $CL --set depth.center_pool=grid --set depth.center_depth_fit=$FIT14 --init-from runs/joint17/best.pt --out runs/center17-joint17

# ---- Session 15 (docs/results.md section 16) ----
# The data again on a new machine (14 min with -j 2 on this one; the commands of "Session 14"), and two more real-mesh
# renders (new cameras, materials, lights, backgrounds; same split), pooled into a mix with five renders per model:
$P render --meshes data_out/meshes --out data_out/real-meshes-s3 --views 12 --size 128 --seed 3 --split-seed 0 -j 2
$P render --meshes data_out/meshes --out data_out/real-meshes-s4 --views 12 --size 128 --seed 4 --split-seed 0 -j 2
$P meshes mix --synth data_out/synth1200 --real data_out/real-meshes --real data_out/real-meshes-s1 --real data_out/real-meshes-s2 \
  --real data_out/real-meshes-s3 --real data_out/real-meshes-s4 --real-share 0.25 --out data_out/mixr5
# Every session-15 run starts from the session-14 file (weights/ holds session 15's since its export below):
git show a4ae636:weights/pcfi-cpu-surface-mix50.pt > runs/rel14.pt   # the session-14 file
# The depth stage from the session-14 release on it (its grid head and fit in the run's config), its start on the
# same val views, the curve and the per-domain error:
G15="--preset cpu-surface --set depth.width=0.25 --set depth.center_pool=grid --set depth.center_depth_fit=$FIT14"
$P train --stage depth --data data_out/mixr5 $G15 --init-from runs/rel14.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth18-start
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5 $G15 --init-from runs/rel14.pt \
  --steps 6000 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 40 --preload lazy --no-progress --seed 2 --mirror \
  --out runs/depth18
.venv/bin/python experiments/curves.py --run runs/depth18-start --run runs/depth18 --metric depth_l1 --flat-plane data_out/mixr5 \
  --out docs/images/curve_depth18.png > docs/results/session15/curve_depth18.md
$P export runs/rel14.pt --out runs/rel14-noflip.pt --set depth.flip_test=false   # the start (the session-14 file), no flip test
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/rel14-noflip.pt --weights runs/depth18/best.pt > docs/results/session15/depth_error_d18_$d.md; done
# The joint stage from it (session 14's recipe, 1 800 steps, seed 3, two threads):
J15="--stage joint $G15 --steps 1800 --batch-size 8 --lr 4e-5 --lr-schedule cosine --warmup-steps 20 --weight chamfer=10 --weight depth=0
   --weight depth_l1=1 --gt-points 4096 --eval-every 450 --val-items 200 --checkpoint-every-s 180 --max-minutes 45 --preload lazy --no-progress --seed 3"
OMP_NUM_THREADS=2 $P train $J15 --data data_out/mixr5 --out runs/joint18 --init-from runs/depth18/best.pt
# Its best (step 1 800) with the flip test, picked on 200 val views of each domain against the session-14 file
# (flip test and the fit on, --steps 0), tested, and released:
$P export runs/joint18/best.pt --out runs/j18-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do
  $P train $O14 --data data_out/$d --out runs/val18-j18-$d --init-from runs/j18-flip.pt
  $P train $O14 --data data_out/$d --out runs/val18-rel-$d --init-from runs/rel14.pt
done
for d in synth13 real-meshes; do $P evaluate --weights runs/j18-flip.pt --data data_out/$d $E --out eval_out/s16-j18-$d; done
$P export runs/joint18/best.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true

# ---- Sessions 16 and 17 (docs/results.md section 17) ----
# The data again on a new machine (35 min with -j 2; the commands of "Session 15" and above), and a second set of
# fresh procedural objects pooled in (rifle and airplane gain; every other category is as in mixr5):
$P synth --out data_out/synth1200s1 -n 1200 --views 12 --size 128 --seed 1 -j 2
# Other shapes than the --seed 0 set's (section 17's nearest-neighbour distances, both directions, first 4 096 stored points;
# the last line is two samples of the same object):
.venv/bin/python -c "
import numpy as np, torch
pts = lambda d, c: torch.tensor(np.load(f'data_out/{d}/objects/{c}/{c}-00000.npz')['points'])
nn = lambda a, b: [round(float(torch.cdist(a, b).min(k).values.mean()), 3) for k in (1, 0)]
for c in ('airplane', 'rifle', 'chair'): print(c, nn(pts('synth1200', c)[:4096], pts('synth1200s1', c)[:4096]))
p = pts('synth1200', 'rifle'); print('rifle, same object', nn(p[:4096], p[4096:8192]))"
$P meshes mix --synth data_out/synth1200 --synth data_out/synth1200s1 --real data_out/real-meshes --real data_out/real-meshes-s1 \
  --real data_out/real-meshes-s2 --real data_out/real-meshes-s3 --real data_out/real-meshes-s4 --real-share 0.25 --out data_out/mixr5s
# Every run starts from the session-15 file (still the release):
git show cfb8244:weights/pcfi-cpu-surface-mix50.pt > runs/rel15.pt
$P train --stage depth --data data_out/mixr5s $G15 --init-from runs/rel15.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth19-start
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5s $G15 --init-from runs/rel15.pt \
  --steps 9000 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 100 --eval-every 1500 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 40 --preload lazy --no-progress --seed 4 --mirror \
  --out runs/depth19
.venv/bin/python experiments/curves.py --run runs/depth19-start --run runs/depth19 --metric depth_l1 --flat-plane data_out/mixr5s \
  --out docs/images/curve_depth19.png > docs/results/session17/curve_depth19.md
$P export runs/rel15.pt --out runs/rel15-noflip.pt --set depth.flip_test=false
for d in synth13 real-meshes; do .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val \
  --weights runs/rel15-noflip.pt --weights runs/depth19/best.pt > docs/results/session17/depth_error_d19_$d.md; done
for s in train val; do .venv/bin/python experiments/depth_error.py --data data_out/mixr5s --items 260 --split $s \
  --weights runs/depth19/best.pt > docs/results/session17/depth_error_d19_mixr5s_$s.md; done
OMP_NUM_THREADS=2 $P train ${J15/--seed 3/--seed 5} --data data_out/mixr5s --out runs/joint19 --init-from runs/depth19/best.pt
# Its best (step 1 350) with the flip test against the release on 200 val views of each domain (not better on
# real meshes, so not tested or released):
$P export runs/joint19/best.pt --out runs/j19-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do
  $P train $O14 --data data_out/$d --out runs/val19-j19-$d --init-from runs/j19-flip.pt
  $P train $O14 --data data_out/$d --out runs/val19-rel-$d --init-from runs/rel15.pt
done
for r in val19-j19-synth13 val19-rel-synth13 val19-j19-real-meshes val19-rel-real-meshes joint19; do
  grep '"event": "val"' runs/$r/log.jsonl | sed "s|^{|{\"run\": \"runs/$r\", |"; done > docs/results/session17/val_records.jsonl
# PSGN on mixr5, the release's data (as runs/psgn-mixf12 of section 12e; stopped by --max-minutes 20 at step 2 802), tested:
OMP_NUM_THREADS=2 $P train --stage psgn --preset cpu --init-from weights/psgn-cpu-synth13.pt --batch-size 8 --lr 1e-4 \
  --lr-schedule cosine --warmup-steps 100 --eval-every 1000 --val-items 200 --checkpoint-every-s 180 --preload lazy --no-progress \
  --seed 0 --data data_out/mixr5 --out runs/psgn-mixr5 --steps 3000 --max-minutes 20
for d in synth13 real-meshes; do $P evaluate --weights runs/psgn-mixr5/best.pt --data data_out/$d $E --out eval_out/s17-psgn-mixr5-$d; done

# ---- Session 18 (docs/results.md section 18) ----
# The data of session 17 survived on this machine. Where the depth error is (silhouette edge, self-occlusion edges,
# interior; per category; a figure of 8 evenly spaced val views):
.venv/bin/python experiments/depth_where.py --data data_out/mixr5s --items 260 --weights runs/depth19/best.pt \
  --figure docs/images/depth_where_d19.png --show 8 > docs/results/session18/depth_where_d19_mixr5s_val.md
# The depth network at twice the width (Net2WiderNet from depth19's best, float32 so the copy is exact), L1, lr 1e-4:
$P export runs/depth19/best.pt --out runs/d19w50.pt --dtype float32 --set depth.width=0.5
G18W="--preset cpu-surface --set depth.width=0.5 --set depth.center_pool=grid --set depth.center_depth_fit=$FIT14"
$P train --stage depth --data data_out/mixr5s $G18W --init-from runs/d19w50.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth20w-start
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5s $G18W --init-from runs/d19w50.pt \
  --steps 10000 --batch-size 8 --lr 1e-4 --lr-schedule cosine --warmup-steps 200 --eval-every 1250 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 100 --preload lazy --no-progress --seed 6 --mirror \
  --out runs/depth20w

# ---- Sessions 19 and 20 (docs/results.md section 18) ----
# The data again on a new machine (the commands of "Sessions 16 and 17" and above), then every run from the
# session-15 file (still the release):
git show cfb8244:weights/pcfi-cpu-surface-mix50.pt > runs/rel15.pt
# The offset head (zero at the start, so its start is depth19's: checked on the same val views), then depth19's
# recipe exactly (same seed, so the same batches) with the head on, for a controlled pair with runs/depth19
# (stopped by hand at step 4 516, after three val points that matched depth19's):
$P train --stage depth --data data_out/mixr5s $G15 --set depth.offset_head=true --init-from runs/rel15.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth20o-start
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5s $G15 --set depth.offset_head=true --init-from runs/rel15.pt \
  --steps 9000 --batch-size 8 --lr 3e-5 --lr-schedule cosine --warmup-steps 100 --eval-every 1500 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 50 --preload lazy --no-progress --seed 4 --mirror \
  --out runs/depth20o
.venv/bin/python experiments/curves.py --run runs/depth20o-start --run runs/depth20o --metric depth_l1 --flat-plane data_out/mixr5s \
  --out docs/images/curve_depth20o.png > docs/results/session20/curve_depth20o.md
# What the offset head outputs after 4 516 steps (its checkpoint at the stop), on the 260 val views:
.venv/bin/python -c "
import torch
from pc_from_image.data.dataset import SynthDataset
from pc_from_image.models.build import load_model
from pc_from_image.training.loop import evenly_spaced
from pc_from_image.training.samples import TrainingSamples
model, _ = load_model('runs/depth20o/last.pt', torch.device('cpu')); model.eval(); net = model.depth_net
s = TrainingSamples(SynthDataset('data_out/mixr5s', 'val', preload=False, n_points=1), model.config)
with torch.no_grad():
    o = torch.cat([net.offset_head(net.encoder(net._input(s[i]['image'][None], s[i]['mask'][None]))[1].flatten(1))[:, 0]
                   for i in evenly_spaced(len(s), 260)])
print('mean', round(float(o.mean()), 4), 'mean |.|', round(float(o.abs().mean()), 4), 'std', round(float(o.std()), 4))"
# Whether the image tells each view's remaining offset at all: a ridge probe from the release's pool5 map:
.venv/bin/python experiments/offset_probe.py --data data_out/mixr5s --weights runs/rel15.pt --train-items 4000 --items 260 \
  > docs/results/session20/offset_probe_rel15_mixr5s_val.md
# The depth network at twice the width again (session 18's run was lost), from the release, at a lower rate:
$P export runs/rel15.pt --out runs/rel15w50.pt --dtype float32 --set depth.width=0.5
$P train --stage depth --data data_out/mixr5s $G18W --init-from runs/rel15w50.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/depth21w-start
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5s $G18W --init-from runs/rel15w50.pt \
  --steps 6500 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 200 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 62 --preload lazy --no-progress --seed 8 --mirror \
  --out runs/depth21w
# (stopped by --max-minutes at step 4 592, then resumed to the end: the budget counts the time already trained)
OMP_NUM_THREADS=2 $P train --stage depth --data data_out/mixr5s $G18W --init-from runs/rel15w50.pt \
  --steps 6500 --batch-size 8 --lr 5e-5 --lr-schedule cosine --warmup-steps 200 --eval-every 1000 --val-items 260 \
  --weight depth=0 --weight depth_l1=1 --checkpoint-every-s 180 --max-minutes 80 --preload lazy --no-progress --seed 8 --mirror \
  --out runs/depth21w --resume
.venv/bin/python experiments/curves.py --run runs/depth21w-start --run runs/depth21w --metric depth_l1 --flat-plane data_out/mixr5s \
  --out docs/images/curve_depth21w.png > docs/results/session20/curve_depth21w.md
# Kept for the next session's joint stage (the machine may not come back), not a release:
$P export runs/depth21w/best.pt --out weights/pcfi-cpu-surface-w50-depth.pt --set depth.flip_test=true
$P train --stage depth --data data_out/mixr5s $G18W --init-from weights/pcfi-cpu-surface-w50-depth.pt \
  --steps 0 --val-items 260 --weight depth=0 --weight depth_l1=1 --preload lazy --no-progress --seed 0 --out runs/w50-file-check

# ---- Session 21 (docs/results.md section 19) ----
# The widened depth network left out of weights/ at this session's release (its file as session 20 committed it):
git show 4359dce:weights/pcfi-cpu-surface-w50-depth.pt > weights/pcfi-cpu-surface-w50-depth.pt
# The joint stage at depth.width=0.5, from the widened depth network kept in weights/ by session 20, on the data it was
# trained on (mixr5s), session 15's joint recipe (J15 above) with a new seed and a longer budget (58 min here, joint19 took 42 min):
OMP_NUM_THREADS=2 $P train $J15 --set depth.width=0.5 --max-minutes 70 --seed 5 --data data_out/mixr5s --out runs/joint21w \
  --init-from weights/pcfi-cpu-surface-w50-depth.pt
$P export runs/joint21w/best.pt --out runs/j21w-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do
  $P train $O14 --set depth.width=0.5 --data data_out/$d --out runs/val21-j21w-$d --init-from runs/j21w-flip.pt
done
# Its start (the widened depth network with the release's completion) and the release, on the same views; the depth
# error of both depth networks per domain:
for d in synth13 real-meshes; do
  $P train $O14 --set depth.width=0.5 --data data_out/$d --out runs/val21-w50depth-$d --init-from weights/pcfi-cpu-surface-w50-depth.pt
  $P train $O14 --data data_out/$d --out runs/val21-rel-$d --init-from runs/rel15.pt
  .venv/bin/python experiments/depth_error.py --data data_out/$d --items 260 --split val --weights runs/rel15.pt \
    --weights weights/pcfi-cpu-surface-w50-depth.pt > docs/results/session21/depth_error_w50_$d.md
done
# The same on mixr5 (the release's joint data: 43 % real-mesh train objects against mixr5s's 36 %), same seed:
$P meshes mix --synth data_out/synth1200 --real data_out/real-meshes --real data_out/real-meshes-s1 --real data_out/real-meshes-s2 \
  --real data_out/real-meshes-s3 --real data_out/real-meshes-s4 --real-share 0.25 --out data_out/mixr5
OMP_NUM_THREADS=2 $P train $J15 --set depth.width=0.5 --max-minutes 62 --seed 5 --data data_out/mixr5 --out runs/joint21m \
  --init-from weights/pcfi-cpu-surface-w50-depth.pt
$P export runs/joint21m/best.pt --out runs/j21m-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do
  $P train $O14 --set depth.width=0.5 --data data_out/$d --out runs/val21-j21m-$d --init-from runs/j21m-flip.pt
done
# Better than the release on both val domains, so tested, and better on every test metric of both: released
for d in synth13 real-meshes; do $P evaluate --weights runs/j21m-flip.pt --data data_out/$d $E --out eval_out/s21-j21m-$d; done
$P export runs/joint21m/best.pt --out weights/pcfi-cpu-surface-mix50.pt --set depth.flip_test=true
git rm weights/pcfi-cpu-surface-w50-depth.pt   # its joint stage is the release now
for r in val21-rel-synth13 val21-rel-real-meshes val21-w50depth-synth13 val21-w50depth-real-meshes val21-j21w-synth13 \
  val21-j21w-real-meshes val21-j21m-synth13 val21-j21m-real-meshes joint21w joint21m; do
  grep '"event": "val"' runs/$r/log.jsonl | sed "s|^{|{\"run\": \"runs/$r\", |"; done > docs/results/session21/val_records.jsonl
# One photo through model.reconstruct, two threads, the session-15 file against this one (medians of 14, rotating order):
.venv/bin/python experiments/reconstruct_speed.py runs/rel15.pt weights/pcfi-cpu-surface-mix50.pt
# 900 more joint steps from the release's run at half its rate (seed 6), picked on val as above (not better on both: not tested):
OMP_NUM_THREADS=2 $P train $J15 --set depth.width=0.5 --steps 900 --lr 2e-5 --max-minutes 28 --seed 6 --data data_out/mixr5 \
  --out runs/joint21c --init-from runs/joint21m/best.pt
$P export runs/joint21c/best.pt --out runs/j21c-flip.pt --set depth.flip_test=true
for d in synth13 real-meshes; do
  $P train $O14 --set depth.width=0.5 --data data_out/$d --out runs/val21-j21c-$d --init-from runs/j21c-flip.pt
done
for r in val21-j21c-synth13 val21-j21c-real-meshes joint21c; do
  grep '"event": "val"' runs/$r/log.jsonl | sed "s|^{|{\"run\": \"runs/$r\", |"; done >> docs/results/session21/val_records.jsonl
