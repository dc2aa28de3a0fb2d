# monocle tasks. `just --list` shows them.

data := env_var_or_default("MONOCLE_DATA", justfile_directory() + "/../shared/data")

# Render a synthetic sequence, run the VO on it and print its error (the README's main command).
demo out="out/demo":
    cargo run --release -p monocle -- demo --out {{out}}

# The test suite, exactly as CI runs it.
test:
    MONOCLE_DATA={{data}} cargo test --workspace

# Every example, once, on rendered data in its layout (as CI runs them).
examples:
    bash scripts/run_examples.sh

# Benchmarks (criterion).
bench:
    MONOCLE_DATA={{data}} cargo bench --workspace

# Formatting and lints, as CI checks them.
lint:
    cargo fmt --all --check
    cargo clippy --workspace --all-targets -- -D warnings

# Run the VO on the VAMR parking sequence.
parking:
    cargo run --release -p monocle -- run {{data}}/parking --out out/parking

# Run the VO on the first 51 frames of KITTI 06.
kitti:
    cargo run --release -p monocle -- run {{data}}/kitti06_first51 --out out/kitti06_first51

# Geometry solvers against OpenCV on the same correspondences, in one run
# (needs `pip install opencv-python-headless`).
bench-geometry:
    cargo bench -p monocle-geometry
    python3 scripts/bench_opencv_geometry.py

# Property tests with many random cases (a random seed each run).
soak cases="1000":
    PROPTEST_CASES={{cases}} PROPTEST_RNG_SEED=$(date +%s) cargo test --workspace --release -- --test-threads 2

# Detection, pyramid and KLT against OpenCV on the same KITTI frames and points, in one run
# (needs `pip install opencv-python-headless`).
bench-tracking:
    MONOCLE_DATA={{data}} cargo bench -p monocle-features -p monocle-tracking
    python3 scripts/bench_opencv_tracking.py

# Bundle adjustment against Ceres on the same rendered BAL problems, in one run
# (needs `apt-get install libceres-dev` and g++).
bench-ba:
    cargo bench -p monocle-optim
    python3 scripts/bench_ceres_ba.py
