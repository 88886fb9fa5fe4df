#!/bin/sh
# Trains the small config with semm train and with the PyTorch twin (bench/torch_train_twin.py,
# written from the spec and checked against the original's golden training step) from the same
# initial weights on the same minibatches, and prints both runs' G-step losses in windows. The
# runs differ only in their noise maps and random target ages. It tells whether a loss curve is
# the objective's behaviour or this port's.
#   usage: bench/compare_training.sh BUILD_DIR DATA_DIR OUT_DIR [ITERS=150] [SEED=1] [PAIRS=2]
set -eu
[ $# -ge 3 ] || { echo "usage: $0 BUILD_DIR DATA_DIR OUT_DIR [ITERS] [SEED] [PAIRS]" >&2; exit 2; }
build=$1 data=$2 out=$3 iters=${4:-150} seed=${5:-1} pairs=${6:-2}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
"$build/bench/twin_batches" --data "$data" --out "$out/twin" --calls $((2 * iters)) --seed "$seed" --batch "$pairs"
"$build/examples/semm" train --data "$data" --config small --out "$out/semm" --iters "$iters" --batch "$pairs" \
  --seed "$seed" --no-progress
/usr/bin/python3 "$here/torch_train_twin.py" --weights "$out/twin/w0.safetensors" --train-batches "$out/twin/batches.f32" \
  --pairs "$pairs" --iters "$iters" --csv "$out/twin/losses.csv" 2> "$out/twin/log.txt"
rm -f "$out/twin/batches.f32"
/usr/bin/python3 - "$out/semm/losses.csv" "$out/twin/losses.csv" <<'PY'
import csv, sys
keys = ["G_L1", "G_L1_dpmap", "G_L1_cyc_dpmap", "G_L1_seg", "G_FM", "G_FM_mix", "total"]
for path, who in zip(sys.argv[1:], ("semm", "PyTorch twin")):
    rows = [r for r in csv.DictReader(open(path)) if r.get("step", "G") == "G"]
    w = max(1, len(rows) // 6)
    print("%s (%s): G-step losses, means over %d iterations" % (who, path, w))
    print("  iters    " + " ".join("%-14s" % k for k in keys))
    for i in range(0, len(rows) - w + 1, w):
        part = rows[i:i + w]
        print("  %4d-%-4d" % (i, i + w - 1) + " ".join("%-14.4f" % (sum(float(r[k]) for r in part) / w) for k in keys))
PY
