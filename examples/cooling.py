"""A freely cooling 2D granular gas: Haff's law, cooling per collision, a2, clustering.

Usage:  python examples/cooling.py OUTDIR [--quick]     (see edmd.demo.cooling for the systems)
"""

import sys

import matplotlib

matplotlib.use("Agg")

from edmd.demo.cooling import cooling_figures  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "cooling-figures"
numbers = cooling_figures(out, quick="--quick" in sys.argv)
print({k: v for k, v in numbers.items() if k != "sections"})
