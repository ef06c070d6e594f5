"""The performance table of ``wormfield perf`` (field against the NumPy/SciPy reference,
body, coupled run with and without logging, batch), as a script:

    python benchmarks/bench_field.py [--quick] [--precision f32|f64] [--json FILE]
"""

import argparse

from wormfield.cli import main

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--json")
    a = ap.parse_args()
    argv = ["perf", "--precision", a.precision] + (["--quick"] if a.quick else []) + (["--json", a.json, "--force"] if a.json else [])
    raise SystemExit(main(argv))
