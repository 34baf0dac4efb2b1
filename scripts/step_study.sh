#!/usr/bin/env bash
# The step-counted budget study of docs/depth-model.md ("Step-counted budgets"): each job trains one
# group of models for a list of seeds, one after the other, in one process (one torch thread). Run two
# at a time on a 2-core machine. Every run checkpoints and resumes: rerunning a job continues it.
#   scripts/step_study.sh JOB:SEEDS [JOB:SEEDS ...]      e.g. fused:5-8   unet:5,6   wo_finetune:0-3
# JOB is fused (the shipped recipe, the camera CVAE and the stage-1 CVAE they share), unet (the U-Net
# and its stage 1) or wo_finetune. OUT (default out/models_v17_steps), STAGE1, STAGE2 override the folders.
# When a job's seeds are done, evaluate them (docs/depth-model.md) and keep the results.json under
# models/results/ so the seeds count in later sessions too (evaluate --with).
set -euo pipefail
py=${PYTHON:-.venv/bin/python}
out=${OUT:-out/models_v17_steps}
s1=${STAGE1:-datasets/stage1b}; s2=${STAGE2:-datasets/stage2q}
common=(--stage1 "$s1" --stage2 "$s2" --limit2 100 --radar-planes --decoder-fusion 3)
[ $# -ge 1 ] || { sed -n '2,9p' "$0"; exit 2; }
for job in "$@"; do
  group=${job%%:*}; seeds=${job#*:}
  case $group in
    fused) models=fused_unfrozen,camera; steps=s1_cvae=691,fused_unfrozen=174,camera=230 ;;
    unet) models=unet; steps=s1_unet=379,unet=130 ;;
    wo_finetune) models=wo_finetune; steps=wo_finetune=756 ;;
    *) echo "step_study: unknown job '$group' in '$job' (fused, unet or wo_finetune)" >&2; exit 2 ;;
  esac
  list=()
  for part in ${seeds//,/ }; do
    if [[ $part =~ ^([0-9]+)-([0-9]+)$ ]]; then list+=($(seq "${BASH_REMATCH[1]}" "${BASH_REMATCH[2]}"))
    elif [[ $part =~ ^[0-9]+$ ]]; then list+=("$part")
    else echo "step_study: '$part' in '$job' is not a seed or a range like 5-8" >&2; exit 2; fi
  done
  for s in "${list[@]}"; do
    mkdir -p "$out/seed$s"
    echo "$(date -u +%FT%TZ) $group seed $s: start"
    "$py" -m fusegrasp_models.train --models "$models" "${common[@]}" --out "$out/seed$s" --seed "$s" \
      --steps "$steps" >> "$out/seed$s-$group.log" 2>&1 || { echo "$group seed $s failed: $out/seed$s-$group.log" >&2; exit 1; }
    echo "$(date -u +%FT%TZ) $group seed $s: done"
  done
done
