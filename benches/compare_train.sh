#!/usr/bin/env bash
# Training throughput (samples/s, batch 256, paper size) and one-sample decode latency of
# pita (burn, flex CPU backend) beside PyTorch CPU with the same networks and losses, in
# one run on the same machine. Needs `pip install torch numpy` and a release build.
#   cargo build --release [--features x86-v4] && bash benches/compare_train.sh
# Env: PITA (binary, default target/release/pita), STEPS (timed steps, default 10),
#      OUT (folder for pita.json, torch.json, default report/bench).
set -euo pipefail
cd "$(dirname "$0")/.."
PITA=${PITA:-target/release/pita}
STEPS=${STEPS:-10}
OUT=${OUT:-report/bench}
mkdir -p "$OUT"
"$PITA" bench --variants ae,action,pita-rec --steps "$STEPS" --json "$OUT/pita.json"
# pita keeps freed buffers for reuse (src/model/optim.rs, reuse_freed_buffers); PyTorch
# gets the same glibc settings, so the comparison is of the code and not of the allocator
# (it gains 5-10 % from them too). TORCH_GLIBC_DEFAULTS=1 runs it with glibc's defaults.
if [ -z "${TORCH_GLIBC_DEFAULTS:-}" ]; then
  export GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=1073741824
fi
python3 benches/train_torch.py --threads "$(nproc)" --steps "$STEPS" --json "$OUT/torch.json"
unset GLIBC_TUNABLES
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
p = {r["variant"]: r for r in json.load(open(f"{out}/pita.json"))}
t = json.load(open(f"{out}/torch.json"))
tr = {r["variant"]: r for r in t["rows"]}
import os
alloc = "glibc defaults" if os.environ.get("TORCH_GLIBC_DEFAULTS") else "pita's allocator settings"
print(f"\npita vs torch {t['torch']} ({t['threads']} threads, {alloc}), training samples/s at batch 256")
print("variant   pita   torch  ratio   | decode ms: pita  torch")
for v, ref in [("ae", "ae"), ("action", "action"), ("action", "action-prefix"), ("pita-rec", "pita-rec")]:
    a, b = p[v], tr[ref]
    print(f"{v:<8} {a['samples_per_s']:>6.0f} {b['samples_per_s']:>6.0f} {a['samples_per_s'] / b['samples_per_s']:>6.2f}x"
          f"  | {a['decode_ms']:>6.3f} {b['decode_ms']:>6.3f}   (torch: {ref})")
PY
