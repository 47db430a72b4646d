# CI: the test suite and its whole-physics second tier, then a batch calibration split over a matrix of shards, merged and
# compared with the stored baseline (exit 1 when a status, parameter or measure moved by more
# than 2 %). To calibrate your own datasets, point LAB and CAMPAIGNS at lab_data/ and
# calibration/ and store their merged batch.json as the baseline (README, "Batch").
name: ci
on: [push, pull_request]

env:
  LAB: tests/data/batch/lab
  CAMPAIGNS: tests/data/batch/campaigns
  BASELINE: .ci/batch_baseline.json
  SHARDS: 2

jobs:
  test:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - run: .ci/run

  physics:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - run: .ci/physics

  batch:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        shard: [1, 2]          # one entry per shard, 1..SHARDS
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - run: cargo build --release
      # Exit 1 (a target not met) is judged by the merge job against the baseline.
      - run: |
          ./target/release/bpmcal batch "$LAB" --campaigns "$CAMPAIGNS" \
            --shard ${{ matrix.shard }}/$SHARDS --out out/shard-${{ matrix.shard }} || [ $? -eq 1 ]
      - uses: actions/upload-artifact@v4
        with:
          name: shard-${{ matrix.shard }}
          path: out/shard-${{ matrix.shard }}

  merge:
    needs: batch
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - run: cargo build --release
      - uses: actions/download-artifact@v4
        with:
          path: out
      # Refuses a missing or repeated shard; fails on a regression against the baseline.
      - run: |
          ./target/release/bpmcal batch --merge out/shard-* --out out/batch \
            --baseline "$BASELINE"
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: batch-summary
          path: out/batch
