#!/bin/bash
# Edge-case mining as a Slurm job array: each array task runs its shard of one job
# (`pita mine --shard auto` reads SLURM_ARRAY_TASK_ID / _MIN / _MAX or _COUNT), writing to
# its own folder on the shared file system; a last job merges them.
#
#   sbatch deploy/slurm/mine.sbatch                      # 16 shards (the --array below)
#   sbatch --dependency=afterok:<JOBID> --wrap \
#       "pita merge $SHARED/mined/shard-* --out $SHARED/mined/all"
#
# Set SHARED (a folder every node sees) and PITA (the binary) in the environment or here.
#SBATCH --job-name=pita-mine
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=%x-%A_%a.out

set -euo pipefail
SHARED=${SHARED:-$HOME/pita}
PITA=${PITA:-pita}
DATA=${DATA:-$SHARED/data}          # the rounD data/ folder
OUT=$SHARED/mined/shard-${SLURM_ARRAY_TASK_ID}

# Every task runs the same job (same data, target, budget and seed); only its part differs.
"$PITA" mine --data "$DATA" \
    --target "${TARGET:-collision}" --budget "${BUDGET:-1000000}" --seed "${SEED:-1}" \
    --shard auto --out "$OUT" --force
