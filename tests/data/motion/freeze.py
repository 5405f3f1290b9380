"""Re-freeze problems.json (one arm) and dual_problems.json (two arms): draw the benchmark
families and record SQP's bounds.

    PYTHONPATH=. python tests/data/motion/freeze.py   # also rewrites docs/results/bench-motion.txt
"""
from benchmarks.motion import main

if __name__ == "__main__":
    raise SystemExit(main(["--seed", "0", "--n", "20", "--freeze", "tests/data/motion/problems.json",
                           "--freeze-dual", "tests/data/motion/dual_problems.json"]))
