#!/bin/sh
# semm train and the PyTorch twin (bench/torch_train_twin.py --train-batches) from the initial
# weights and minibatches that twin_batches writes: the first G step's L1 terms of rec, mix and
# mix_seg must agree. They depend only on E, G, T_exp and the batch (not on the D step before
# them, nor on the noise maps, whose strengths start at 0), so this checks the weights, the
# dataset's batches and the G-side forward on real data end to end, across the two programs.
#   usage: twin_training_test.sh BUILD_DIR SHARED_DIR SOURCE_DIR WORK_DIR   (exit 77: skipped)
set -eu
bin=$1 shared=$2 src=$3 out=$4
data=$shared/data/facescape_sample
[ -d "$data" ] || { echo "SKIP: $data not found (../shared is absent)"; exit 77; }
/usr/bin/python3 -c 'import torch' 2>/dev/null || { echo "SKIP: python3 with torch is not installed"; exit 77; }
rm -rf "$out"
mkdir -p "$out"
"$bin/bench/twin_batches" --data "$data" --out "$out/twin" --calls 2 --seed 1 --batch 2
SEMM_QUIET=1 "$bin/examples/semm" train --data "$data" --config small --out "$out/semm" --iters 1 --batch 2 --seed 1 \
  --no-progress
/usr/bin/python3 "$src/bench/torch_train_twin.py" --weights "$out/twin/w0.safetensors" \
  --train-batches "$out/twin/batches.f32" --pairs 2 --iters 1 --csv "$out/twin/losses.csv"
/usr/bin/python3 - "$out/semm/losses.csv" "$out/twin/losses.csv" <<'PY'
import csv, sys
ours = [r for r in csv.DictReader(open(sys.argv[1])) if r["step"] == "G"][0]
twin = list(csv.DictReader(open(sys.argv[2])))[0]
worst = 0.0
for k in ("G_L1", "G_L1_dpmap", "G_L1_mix", "G_L1_seg"):
    a, b = float(ours[k]), float(twin[k])
    rel = abs(a - b) / max(abs(b), 1e-12)
    worst = max(worst, rel)
    print("%-12s semm %.7g  twin %.7g  rel %.2e" % (k, a, b, rel))
print("worst relative difference %.2e (limit 1e-4)" % worst)
sys.exit(0 if worst <= 1e-4 else 1)
PY
