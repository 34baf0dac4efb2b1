#!/usr/bin/env bash
# Train the depth models of docs/depth-model.md for seeds 0-2 (ablations wo_rgb, wo_depth: seed 0) on a 2-core machine: two training processes at a time (one torch thread each), balanced so
# both finish at about the same time. Every run checkpoints and resumes, so the script can be stopped
# and started again.
#   studies/train_depth_seeds.sh STAGE1 STAGE2 OUT [B1 B2]
# REUSE=<earlier OUT>: copy from there the stage-1 runs instead of training them again (REUSE_RUNS:
# which runs; default: every stage-1 run); a finished checkpoint of the same spec and set size is the
# same model (train.py refuses one of another spec or size, so only copy runs whose recipe is
# unchanged). TRAIN_ARGS: extra arguments for every fusegrasp_models.train call (e.g.
# --transparent-weight 1 for the paper's unweighted stage-2 loss).
set -euo pipefail
s1=${1:?stage-1 set}; s2=${2:?stage-2 set}; out=${3:?output folder}; b1=${4:-360}; b2=${5:-240}
py=${PYTHON:-.venv/bin/python}
mkdir -p "$out"
if [ -n "${REUSE:-}" ]; then
  for s in 0 1 2; do
    mkdir -p "$out/seed$s"
    for f in ${REUSE_RUNS:-s1_cvae s1_unet s1_direct s1_cvae_norgb s1_cvae_nodepth}; do
      if [ -f "$REUSE/seed$s/$f.pt" ] && [ ! -f "$out/seed$s/$f.pt" ]; then cp "$REUSE/seed$s/$f.pt" "$out/seed$s/"; fi
    done
  done
fi
train() {  # seed models
  "$py" -m fusegrasp_models.train --models "$2" --stage1 "$s1" --stage2 "$s2" --out "$out/seed$1" --seed "$1" \
    --budget1 "$b1" --budget2 "$b2" ${TRAIN_ARGS:-} >> "$out/seed$1-${2//,/+}.log" 2>&1
}
# process A: the CVAE family (stage 1, FuseGrasp stage 2, camera-only fine-tune) of every seed, one
# "w/o fine-tune", two direct-fusion seeds and one unfrozen FuseGrasp; process B: the U-Net of every
# seed, the other two "w/o fine-tune" runs, the w/o RGB / w/o depth ablations, the third direct-fusion
# seed and the other two unfrozen FuseGrasp runs.
( for s in 0 1 2; do train $s fused,camera,wo_radar; done; train 2 wo_finetune; train 0 direct; train 1 direct
  train 2 fused_unfrozen ) &
a=$!
( for s in 0 1 2; do train $s unet; done; train 0 wo_finetune; train 1 wo_finetune; train 0 wo_rgb,wo_depth
  train 2 direct; train 0 fused_unfrozen; train 1 fused_unfrozen ) &
b=$!
wait $a; wait $b
echo "done: $out (logs $out/seed*-*.log)"
