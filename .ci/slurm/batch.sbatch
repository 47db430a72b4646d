#!/usr/bin/env bash
# Batch calibration as a Slurm job array: one task per shard, then a merge job.
#   sbatch --array=1-8 .ci/slurm/batch.sbatch            # 8 shards of lab_data/
#   sbatch --dependency=afterany:<array job id> .ci/slurm/merge.sbatch 8
# Each task calibrates the datasets whose folder name hashes into its shard (README, "Batch"),
# with every core Slurm gives it; its outputs go to out/batch/shard-<K>/.
#SBATCH --job-name=bpmcal-batch
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --output=out/batch/slurm-%A_%a.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
LAB=${LAB:-lab_data}
CAMPAIGNS=${CAMPAIGNS:-calibration}
N=${SLURM_ARRAY_TASK_COUNT:?submit as an array: sbatch --array=1-N}
K=${SLURM_ARRAY_TASK_ID:?}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# --resume: a task requeued after preemption replays its finished simulations.
# Exit 1 (a target not met) is a result, not a failure of the task.
./target/release/bpmcal batch "$LAB" --campaigns "$CAMPAIGNS" --shard "$K/$N" \
  --out "out/batch/shard-$K" --resume || [ $? -eq 1 ]
