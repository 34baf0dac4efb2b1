#!/usr/bin/env bash
# Train the depth models of record (docs/results.md, docs/depth-model.md "Reproduce"): each job trains
# one group of models for a list of seeds, one after the other, in one process (one torch thread). Run
# two at a time on a 2-core machine. Every run checkpoints and resumes: rerunning a job continues it.
#   scripts/train_depth_record.sh JOB:SEEDS [JOB:SEEDS ...]      e.g. fused:0-8  blend:0-8  unet:0-8  wo_finetune:0-3
# JOB: fused (the stage-1 CVAE, the camera CVAE fine-tuned from it, and the unblended fused_unfrozen),
# blend (the shipped recipe: stage 2 with the radar blend from the fused job's stage-1 CVAE of the same
# seed, copied; run it after that seed's fused job), unet (the U-Net and its stage 1) or wo_finetune.
# OUT (default out/models_steps) and BLEND_OUT (default out/models_blend), STAGE1, STAGE2 override the folders.
# Then evaluate (docs/depth-model.md) and keep the results.json under models/results/ (evaluate --with).
set -euo pipefail
py=${PYTHON:-.venv/bin/python}
out=${OUT:-out/models_steps}
blend_out=${BLEND_OUT:-out/models_blend}
s1=${STAGE1:-datasets/stage1b}; s2=${STAGE2:-datasets/stage2q}
common=(--stage1 "$s1" --stage2 "$s2" --limit2 100 --radar-planes --decoder-fusion 3)
[ $# -ge 1 ] || { sed -n '2,10p' "$0"; exit 2; }
for job in "$@"; do
  group=${job%%:*}; seeds=${job#*:}; dir=$out; extra=()
  case $group in
    fused) models=fused_unfrozen,camera; steps=s1_cvae=691,fused_unfrozen=174,camera=230 ;;
    blend) models=fused_unfrozen; steps=s1_cvae=691,fused_unfrozen=174; dir=$blend_out; extra=(--radar-blend) ;;
    unet) models=unet; steps=s1_unet=379,unet=130 ;;
    wo_finetune) models=wo_finetune; steps=wo_finetune=756 ;;
    *) echo "train_depth_record: unknown job '$group' in '$job' (fused, blend, unet or wo_finetune)" >&2; exit 2 ;;
  esac
  list=()
  for part in ${seeds//,/ }; do
    if [[ $part =~ ^([0-9]+)-([0-9]+)$ ]]; then list+=($(seq "${BASH_REMATCH[1]}" "${BASH_REMATCH[2]}"))
    elif [[ $part =~ ^[0-9]+$ ]]; then list+=("$part")
    else echo "train_depth_record: '$part' in '$job' is not a seed or a range like 5-8" >&2; exit 2; fi
  done
  for s in "${list[@]}"; do
    mkdir -p "$dir/seed$s"
    if [ "$group" = blend ] && [ ! -f "$dir/seed$s/s1_cvae.pt" ]; then
      [ -f "$out/seed$s/s1_cvae.pt" ] || { echo "blend seed $s: run fused:$s first ($out/seed$s/s1_cvae.pt)" >&2; exit 1; }
      cp "$out/seed$s/s1_cvae.pt" "$dir/seed$s/"
    fi
    echo "$(date -u +%FT%TZ) $group seed $s: start"
    "$py" -m fusegrasp_models.train --models "$models" "${common[@]}" "${extra[@]}" --out "$dir/seed$s" --seed "$s" \
      --steps "$steps" >> "$dir/seed$s-$group.log" 2>&1 || { echo "$group seed $s failed: $dir/seed$s-$group.log" >&2; exit 1; }
    echo "$(date -u +%FT%TZ) $group seed $s: done"
  done
done
