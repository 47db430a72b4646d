#!/usr/bin/env bash
# bpmcal against Yade (Debian's yade, JCFpm) on bpmcal's own specimen (packing and bond list),
# the same number of steps, one thread each, in one run on one machine.
#   bash tests/peers/side_by_side.sh [CONFIG] [STEPS] [ROUNDS]
# Needs: apt-get install yade. Writes tests/peers/out/. Not part of .ci/run.
set -euo pipefail
cd "$(dirname "$0")/../.."
CONFIG=${1:-calibration/bench/split10.toml}
STEPS=${2:-20000}
ROUNDS=${3:-3}
OUT=tests/peers/out
mkdir -p "$OUT"
export IPYTHONDIR="$OUT/.ipython"
command -v yade >/dev/null || { echo "yade not found: apt-get install yade" >&2; exit 2; }
cargo build --release --quiet
./target/release/bpmcal export "$CONFIG" --out "$OUT"
for r in $(seq 1 "$ROUNDS"); do
  RAYON_NUM_THREADS=1 ./target/release/bpmcal bench "$CONFIG" --steps "$STEPS" --json > "$OUT/bpmcal_r$r.json"
  yade -n -x -j1 tests/peers/yade_steps.py "$OUT/packing.txt" "$OUT/bonds.txt" "$STEPS" "$OUT/yade_r$r.json" \
    > "$OUT/yade_r$r.log" 2>&1
done
python3 - "$OUT" "$ROUNDS" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
b = [json.load(open(f"{out}/bpmcal_r{r}.json"))["runs"][0] for r in range(1, rounds + 1)]
y = [json.load(open(f"{out}/yade_r{r}.json")) for r in range(1, rounds + 1)]
print("| round | bpmcal particle-steps/s | Yade particle-steps/s | ratio |")
print("|---|---|---|---|")
for r, (p, q) in enumerate(zip(b, y), 1):
    print(f"| {r} | {p['particle_steps_per_s']:.3e} | {q['particle_steps_per_s']:.3e} | {p['particle_steps_per_s'] / q['particle_steps_per_s']:.1f} |")
ratios = [p['particle_steps_per_s'] / q['particle_steps_per_s'] for p, q in zip(b, y)]
print(f"\n{b[0]['particles']} particles, bonds {b[0]['bonds']} (bpmcal) / {y[0]['bonds']} (Yade, "
      f"{y[0]['bonds_listed']} listed), {b[0]['steps']} steps each; median ratio {statistics.median(ratios):.1f}")
PY
