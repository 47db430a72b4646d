#!/usr/bin/env bash
# Merges the shard outputs of .ci/slurm/batch.sbatch into out/batch/all/ (batch.json, .csv,
# .md); refuses a missing or repeated shard. With BASELINE set, exits 1 on a regression.
#   sbatch --dependency=afterany:<array job id> .ci/slurm/merge.sbatch <N>
#SBATCH --job-name=bpmcal-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=out/batch/slurm-merge-%j.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
N=${1:?usage: merge.sbatch N}
dirs=()
for k in $(seq 1 "$N"); do dirs+=("out/batch/shard-$k"); done
./target/release/bpmcal batch --merge "${dirs[@]}" --out out/batch/all ${BASELINE:+--baseline "$BASELINE"}
