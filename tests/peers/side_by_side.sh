#!/usr/bin/env bash
# bpmcal against its peers on bpmcal's own specimen (packing and bond list), the same number
# of steps, one thread each, interleaved in one run on one machine:
#   - Yade (Debian's yade, JCFpm), where `yade` is on the PATH;
#   - LAMMPS bpm/rotational, where LAMMPS_VENV names a venv with PyPI's lammps
#     (python3 -m venv V && V/bin/pip install "lammps[mpi]==2025.7.22.4.0");
#   - a second bpmcal build, where BASE names its binary (an earlier commit, built apart).
#   bash tests/peers/side_by_side.sh [CONFIG] [STEPS] [ROUNDS]
# Writes tests/peers/out/. Not part of .ci/run.
set -euo pipefail
cd "$(dirname "$0")/../.."
CONFIG=${1:-calibration/bench/split10.toml}
STEPS=${2:-20000}
ROUNDS=${3:-3}
OUT=tests/peers/out
mkdir -p "$OUT"
export IPYTHONDIR="$OUT/.ipython"
YADE=$(command -v yade || true)
LAMMPS_VENV=${LAMMPS_VENV:-}
BASE=${BASE:-}
[ -n "$YADE$LAMMPS_VENV$BASE" ] || { echo "no peer: install yade, or set LAMMPS_VENV or BASE" >&2; exit 2; }
cargo build --release --quiet
./target/release/bpmcal export "$CONFIG" --out "$OUT"
rm -f "$OUT"/*_r*.json
for r in $(seq 1 "$ROUNDS"); do
  RAYON_NUM_THREADS=1 ./target/release/bpmcal bench "$CONFIG" --steps "$STEPS" --json > "$OUT/bpmcal_r$r.json"
  if [ -n "$BASE" ]; then
    RAYON_NUM_THREADS=1 "$BASE" bench "$CONFIG" --steps "$STEPS" --json > "$OUT/base_r$r.json"
  fi
  if [ -n "$YADE" ]; then
    yade -n -x -j1 tests/peers/yade_steps.py "$OUT/packing.txt" "$OUT/bonds.txt" "$STEPS" "$OUT/yade_r$r.json" \
      > "$OUT/yade_r$r.log" 2>&1
  fi
  if [ -n "$LAMMPS_VENV" ]; then
    DT=$(python3 -c "import json; print(json.load(open('$OUT/bpmcal_r$r.json'))['runs'][0]['dt_s'])")
    LD_LIBRARY_PATH="$LAMMPS_VENV/lib:${LD_LIBRARY_PATH:-}" OMP_NUM_THREADS=1 "$LAMMPS_VENV/bin/python" \
      tests/peers/lammps_steps.py "$OUT/packing.txt" "$OUT/bonds.txt" "$STEPS" "$DT" "$OUT/lammps_r$r.json" \
      > "$OUT/lammps_r$r.log" 2>&1
  fi
done
python3 - "$OUT" "$ROUNDS" <<'PY'
import json, os, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def runs(name):
    files = [f"{out}/{name}_r{r}.json" for r in range(1, rounds + 1)]
    if not all(os.path.exists(f) for f in files):
        return None
    rs = [json.load(open(f)) for f in files]
    return [x["runs"][0] if "runs" in x else x for x in rs]
b = runs("bpmcal")
peers = [(n, runs(k)) for n, k in [("bpmcal base", "base"), ("Yade JCFpm", "yade"), ("LAMMPS bpm/rotational", "lammps")]]
peers = [(n, p) for n, p in peers if p]
print("| round | bpmcal particle-steps/s | " + " | ".join(f"{n} | ratio" for n, _ in peers) + " |")
print("|---|---|" + "---|---|" * len(peers))
for r in range(rounds):
    cells = [f"{b[r]['particle_steps_per_s']:.3e}"]
    for _, p in peers:
        cells += [f"{p[r]['particle_steps_per_s']:.3e}", f"{b[r]['particle_steps_per_s'] / p[r]['particle_steps_per_s']:.2f}"]
    print(f"| {r + 1} | " + " | ".join(cells) + " |")
print(f"\n{b[0]['particles']} particles, {b[0]['bonds']} bonds, {b[0]['steps']} steps each, dt {b[0]['dt_s']:.4e} s")
for n, p in peers:
    med = statistics.median(x['particle_steps_per_s'] / y['particle_steps_per_s'] for x, y in zip(b, p))
    print(f"median ratio bpmcal / {n}: {med:.2f}")
PY
