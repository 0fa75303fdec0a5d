#!/usr/bin/env bash
# A new category from a folder of meshes, with commands only (docs/datasets.md, "A new category from your own
# meshes"): the meshes and their keypoints -> simulated scans -> dataset -> model -> eval table.
#
#   examples/category_from_meshes/run.sh OUT [DATA]
#
# OUT   the work folder (meshes/, scans/, dataset/, run/, model.pt, metrics.json); every step resumes there.
# DATA  optional: the folder of real test material; its two scanned mugs (YCB 025_mug, the 6-DoF GraspNet mug) join
#       the folder with the keypoints annotated beside this script. Without it the folder holds the simulator's
#       mugs alone.
# Sizes (environment): MESHES (17 exported mugs: mug_0016 falls in val, mug_0002, 0009 and 0013 in test), SCENES
# (three scans of each mesh: 57 with DATA, 51 without), FRAMES (40), WIDTH x HEIGHT (640 x 480), EPOCHS (12);
# KEYSHAPE: the binary (build/keyshape).
set -euo pipefail
out=${1:?usage: run.sh OUT [DATA]}
data=${2:-}
here=$(cd "$(dirname "$0")" && pwd)
keyshape=${KEYSHAPE:-build/keyshape}
meshes=$out/meshes
count=${MESHES:-17}

# 1. The category's meshes, each with NAME.keypoints.yaml beside it (frame object, the mesh's units).
"$keyshape" simulate --category mug --scenes "$count" --seed 0 --export-meshes "$meshes"
if [ -n "$data" ]; then
  cp "$data/mesh_ycb_025_mug/textured.obj" "$meshes/ycb_025_mug.obj"
  cp "$data/mesh_ycb_025_mug/textured.mtl" "$data/mesh_ycb_025_mug/MI_025_mug_MI_025_mug_D.png" "$meshes/"
  cp "$data/mesh_mug_6dofgraspnet/mug.obj" "$meshes/graspnet_mug.obj"
  cp "$here/ycb_025_mug.keypoints.yaml" "$here/graspnet_mug.keypoints.yaml" "$meshes/"
  count=$((count + 2))
fi

# 2. Scans of them as a new category, "cup": scene i holds mesh i modulo their number, scaled by up to 10 %.
"$keyshape" simulate --category "mesh:$meshes" --mesh-category cup --mesh-scale-jitter 0.1 \
  --scenes "${SCENES:-$((3 * count))}" --frames "${FRAMES:-40}" --width "${WIDTH:-640}" --height "${HEIGHT:-480}" \
  --pose-noise-mm 5 --pose-noise-deg 1 --out "$out/scans"

# 3. The dataset: label aligns each scan's mesh to it and carries its keypoints; the grid comes from the meshes' size;
#    splits follow the meshes.
"$keyshape" dataset build --scans "$out/scans" --out "$out/dataset"

# 4. Train, export, and score the never-seen meshes against the truth and the baselines.
"$keyshape" train --dataset "$out/dataset" --out "$out/run" --epochs "${EPOCHS:-12}" $([ -f "$out/run/run.json" ] && echo --resume)
"$keyshape" export "$out/run" --out "$out/model.pt"
"$keyshape" eval --model "$out/model.pt" --dataset "$out/dataset" --split test --baselines --out "$out/metrics.json"
