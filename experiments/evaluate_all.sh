#!/bin/bash
# Every evaluation behind docs/results.md; `experiments/evaluate_all.sh PART...` runs the named parts
# (main oracle encoders refinement robustness shift shift-high rehearsal), no argument = all. Outputs: docs/results/.
set -e
cd "$(dirname "$0")/.."
PY=.venv/bin/python
D=data_out/synth13
M="$PY experiments/methods.py --data $D --out docs/results"
# Sections 2-6 of docs/results.md were measured with the interim release (sha256 c97e4457...), which
# every fine-tuning run started from; recreate it with
#   git show 8cae621:weights/pcfi-cpu-synth13.pt > runs/interim-pcfi-cpu-synth13.pt
I=runs/interim-pcfi-cpu-synth13.pt
# The first release itself left the tree in session 7 (the device tool sends at most 64 MiB); it is restored here:
F=weights/pcfi-cpu-synth13.pt
[ -f $F ] || git show d8804b4:$F > $F
parts=${*:-main oracle encoders refinement robustness shift shift-high rehearsal}
for part in $parts; do
  echo "== $part $(date -u +%T)"
  case $part in
    main) $M --name main --title "Depth intermediation vs PSGN (same data)" --limit 390 \
            --method "ours (weights/pcfi-cpu-synth13.pt)=$F" \
            --method "ours, interim (102.7 min)=$I" \
            --method "PSGN, 106 min=weights/psgn-cpu-synth13.pt" \
            --method "PSGN, first 35 min (step 6000)=runs/cpu-psgn/step6000.pt" ;;
    oracle) $M --name oracle --title "Completion alone, from the ground-truth depth (oracle)" --limit 130 --depth-source gt \
            --method "grid 32^3=runs/cpu-norefine/last.pt" --method "grid 16^3=runs/cpu-grid16/best.pt" \
            --method "grid 8^3=runs/cpu-grid8/best.pt" --method "PCN encoder=runs/cpu-pcn/best.pt" ;;
    encoders) $M --name encoders --title "Grid size and PCN encoder, from predicted depth, no joint stage" --limit 130 \
            --method "grid 32^3=runs/cpu-norefine/last.pt" --method "grid 16^3=runs/cpu-grid16/best.pt" \
            --method "grid 8^3=runs/cpu-grid8/best.pt" --method "PCN encoder=runs/cpu-pcn/best.pt" ;;
    refinement) $M --name refinement --title "3D-2D refinement: 250 joint steps with and without L_d + L_p" --limit 130 \
            --method "start (pretrained, no joint)=runs/cpu-norefine/last.pt" \
            --method "joint without L_d, L_p=runs/cpu-refine-off/last.pt" --method "joint with L_d, L_p=runs/cpu-refine-on/last.pt" ;;
    robustness) $PY experiments/robustness.py --weights $I --data $D --limit 104 --out docs/results ;;
    shift) $PY experiments/methods.py --name shift --title "Domain shift: shifted test objects before / after self-supervised fine-tuning" \
            --data data_out/shifted --out docs/results --limit 260 \
            --method "before (interim weights)=$I" \
            --method "fine-tuned, last=runs/ft-shifted/last.pt" ;;
    shift-high) H=data_out/shifted-high
            $PY experiments/methods.py --name shift-high --title "Viewpoint + appearance shift: fine-tuning variants (260 shifted-high test views)" \
            --data $H --out docs/results --limit 260 \
            --method "before=$I" --method "all, Ld+Lp=runs/ft-high/last.pt" \
            --method "depth, centre detached=runs/ft-high-depth/last.pt" --method "depth, centre from a frozen copy=runs/ft-high-fix/last.pt" \
            --method "depth, BN updated, lr 3e-6=runs/ft-high-bn/last.pt" --method "decoder, Ld+Lp=runs/ft-high-dec/last.pt" \
            --method "completion, Lp=runs/ft-high-lp/last.pt" --method "completion, Lp+coverage=runs/ft-high-cov/last.pt" \
            --method "completion, Lp+coverage, 600 steps=runs/ft-high-cov600/last.pt"
            # The paired test of the default recipe (completion, Lp + coverage, 200 steps) on every test view (564):
            for w in before=$I after=runs/ft-high-cov/last.pt; do
              .venv/bin/pcfi evaluate --weights "${w#*=}" --data $H --split test --out "eval_out/shift-high-${w%%=*}" --no-progress > /dev/null
            done
            $PY experiments/paired.py eval_out/shift-high-before eval_out/shift-high-after --out docs/results/shift-high-paired ;;
    rehearsal) H=data_out/shifted-high R=$F  # docs/results.md section 6c: the release, not the interim
            # Fine-tuned with labelled synth13 batches beside the target terms, or with the source batches alone (control):
            #   pcfi finetune --data synth:$H --weights $R --source synth:$D --train all --steps 600 --batch-size 8 --lr 3e-5
            #     --lr-schedule cosine --warmup-steps 20 --val-fraction 0.02 --eval-every 200 --log-every 20 --no-progress, and
            #   control: --target-weight 0 --out runs/ft-mix-ctrl
            #   mixed:   --target-weight 100 --out runs/ft-mix-cov100                                         (L_p + coverage)
            #   paper:   --target-weight 100 --weight partial_to_full=1,coverage=0 --out runs/ft-mix-paper100    (L_d + L_p)
            #   ldcov:   --target-weight 100 --weight partial_to_full=1,coverage=1 --out runs/ft-mix-ldcov100    (L_d + L_p + coverage)
            # and with --train completion instead of --train all:
            #   cctrl:   --target-weight 0 --out runs/ft-mixc-ctrl
            #   cldcov:  --target-weight 100 --weight partial_to_full=1,coverage=1 --out runs/ft-mixc-ldcov100
            # and, picked on the val split after the rows above, 200 steps instead of 600 (--train all):
            #   mixed200: --steps 200 --target-weight 100 --out runs/ft-mix-cov100-200
            #   ctrl200:  --steps 200 --target-weight 0 --out runs/ft-mix-ctrl-200
            runs="before=$R control=runs/ft-mix-ctrl/last.pt mixed=runs/ft-mix-cov100/last.pt paper=runs/ft-mix-paper100/last.pt ldcov=runs/ft-mix-ldcov100/last.pt cctrl=runs/ft-mixc-ctrl/last.pt cldcov=runs/ft-mixc-ldcov100/last.pt mixed200=runs/ft-mix-cov100-200/last.pt ctrl200=runs/ft-mix-ctrl-200/last.pt"
            for where in val test synth13; do
              for w in $runs; do  # synth13: forgetting, on the source domain's test views as the main table scores them
                args="--data $H --split $where"; [ $where = synth13 ] && args="--data $D --split test --limit 390"
                [ -f "eval_out/rehearsal-$where-${w%%=*}/results.json" ] || \
                  .venv/bin/pcfi evaluate --weights "${w#*=}" $args --out "eval_out/rehearsal-$where-${w%%=*}" --no-progress > /dev/null
              done
              $PY experiments/table.py $(for w in $runs; do echo "${w%%=*}=eval_out/rehearsal-$where-${w%%=*}"; done) \
                --out "docs/results/rehearsal-$where" > /dev/null
              for pair in before:control before:mixed control:mixed before:paper control:paper before:ldcov control:ldcov before:cctrl before:cldcov cctrl:cldcov before:mixed200 before:ctrl200 ctrl200:mixed200; do
                $PY experiments/paired.py "eval_out/rehearsal-$where-${pair%%:*}" "eval_out/rehearsal-$where-${pair#*:}" --by object \
                  --out "docs/results/rehearsal-$where-${pair%%:*}-${pair#*:}" > /dev/null
              done
            done ;;
    *) echo "unknown part $part"; exit 2 ;;
  esac
done
